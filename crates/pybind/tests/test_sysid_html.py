"""upright.sysid's HTML report (#16): the measured trace is drawn over the models, every plot
axis has a unit (the caller's, or read from a column name; seconds on time axes), and Jupyter
shows the page through ``_repr_html_``. The plots are parsed as SVG (XML)."""

import re
import xml.etree.ElementTree as ET

import numpy as np

import upright.sysid

SVG = "{http://www.w3.org/2000/svg}"


def deadband_data(n=2000, seed=3):
    """A first-order plant behind a deadband of 0.25, with a little measurement noise."""
    rng = np.random.default_rng(seed)
    u = np.repeat(rng.uniform(-1, 1, n // 10 + 1), 10)[:n]
    drive = np.where(abs(u) <= 0.25, 0.0, u - 0.25 * np.sign(u))
    y = np.zeros(n)
    for k in range(1, n):
        y[k] = 0.8 * y[k - 1] + drive[k - 1]
    return u, y + 0.01 * rng.standard_normal(n)


def svgs(html):
    return [ET.fromstring(m) for m in re.findall(r"<svg.*?</svg>", html, flags=re.S)]


def axis_labels(svg):
    texts = {t.get("class"): "".join(t.itertext()) for t in svg.iter(f"{SVG}text") if t.get("class")}
    return texts["x-label"], texts["y-label"]


def has_unit(label):
    return re.fullmatch(r".+ \([^()]+\)", label) is not None


def test_html_measured_trace_is_on_top_and_is_the_data():
    u, y = deadband_data()
    report = upright.sysid.identify(u, y, dt=0.01)
    validation = svgs(report.html())[0]
    series = [e for e in validation.iter() if e.get("class") == "series"]
    assert [e.get("data-series") for e in series] == ["declared model", "with identified effects", "measured"]
    measured = series[-1]
    assert float(measured.get("stroke-opacity")) == 1.0
    assert all(float(m.get("stroke-opacity")) < 1.0 for m in series[:-1])
    # The measured polyline is the last 30 % of y (the validation part), one point per sample,
    # its heights an affine decreasing image of the values.
    heights = np.array([float(p.split(",")[1]) for p in measured.get("points").split()])
    truth = y[-len(heights):]
    assert len(heights) == 600
    slope, offset = np.polyfit(truth, heights, 1)
    assert slope < 0
    assert np.max(abs(heights - (slope * truth + offset))) < 0.1


def test_html_every_axis_has_a_unit_from_the_caller():
    u, y = deadband_data()
    report = upright.sysid.identify(u, y, dt=0.01, input_unit="V", output_unit="rad/s")
    labels = [axis_labels(s) for s in svgs(report.html())]
    assert labels == [
        ("time (s)", "y (rad/s)"),
        ("lag (samples)", "autocorrelation (dimensionless)"),
        ("u (V)", "residual (rad/s)"),
        ("u (V)", "effective input (V)"),
    ]
    assert all(has_unit(x) and has_unit(y) for x, y in labels)


def test_html_units_from_dataframe_column_names():
    import pandas as pd
    u, y = deadband_data()
    df = pd.DataFrame({"pwm [1]": u, "speed (rad/s)": y, "t": np.arange(len(u)) * 0.01})
    report = upright.sysid.identify(df, input="pwm [1]", output="speed (rad/s)")
    labels = [axis_labels(s) for s in svgs(report.html())]
    assert labels[0] == ("time (s)", "speed (rad/s)")
    assert labels[3] == ("pwm (1)", "effective input (1)")
    # Without any unit, the axis says whose units it is in rather than printing none.
    plain = upright.sysid.identify(u, y, dt=0.01)
    assert axis_labels(svgs(plain.html())[0]) == ("time (s)", "y (units of y)")


def test_repr_html_of_a_report_is_its_page():
    u, y = deadband_data(n=1000)
    report = upright.sysid.identify(u, y, dt=0.01, output_unit="m")
    page = report._repr_html_()
    assert page == report.html()
    assert page.lstrip().lower().startswith("<!doctype html")
    assert len(svgs(page)) >= 2
