"""upright.sysid: identification on numpy arrays (and DataFrame-like tables) against the Rust
results: the EMPS benchmark (crates/sysid/tests/emps.rs) and synthetic data."""

import json
import os
from pathlib import Path

import numpy as np
import pytest

import upright
import upright.sysid

REPO = Path(__file__).resolve().parents[3]
SHARED = Path(os.environ.get("UPRIGHT_SHARED", REPO.parent / "shared"))
EMPS = SHARED / "data" / "emps"
GTAU = 35.15065188248547  # force per controller volt (EMPS constants.json)
IDIM = f"idim:gain={GTAU!r}"


def emps(name):
    path = EMPS / name
    if not path.is_file():
        pytest.fail(f"EMPS data absent: expected {path} (see shared/data/SOURCES.md)", pytrace=False)
    return np.genfromtxt(path, delimiter=",", names=True)


@pytest.fixture(scope="module")
def emps_report():
    est, val = emps("emps_estimation.csv"), emps("emps_validation_pulses.csv")
    dt = float(np.median(np.diff(est["t"])))
    return upright.sysid.identify(
        est["qm"], est["vir"], dt, model=IDIM, input="qm", output="vir", validation=(val["qm"], val["vir"])
    )


def relerr(report, dataset, when):
    return report.model["relative_error_percent"][dataset][when]


def test_emps_names_coulomb_friction_and_reaches_the_published_error(emps_report):
    r = emps_report
    kinds = [e["kind"] for e in r.effects]
    assert kinds[:2] == ["coulomb_friction", "asymmetric_friction"], kinds
    # As the Rust test: about 17 % before on both files, <= 3.2 % after on the estimation data.
    assert 16.0 < relerr(r, "estimation", "before") < 18.0
    assert 16.0 < relerr(r, "validation", "before") < 18.0
    assert relerr(r, "estimation", "after") <= 3.2
    assert relerr(r, "validation", "after") <= 6.1
    assert abs(r.effects[0]["parameters"]["level"] - 20.3935) < 0.5
    assert 380 < r.model["declared"]["Fv"] < 440
    assert r.after["fit_percent"] > r.before["fit_percent"]
    assert set(r.before) == {"fit_percent", "rmse"}
    assert r.samples == 24841


def test_the_json_and_html_reports(emps_report):
    doc = json.loads(emps_report.to_json())
    assert {"samples", "dt", "model", "before", "after", "effects", "residual"} <= set(doc)
    assert doc["effects"][0]["kind"] == "coulomb_friction"
    assert doc["before"] == emps_report.before
    html = emps_report.html()
    assert html.lstrip().lower().startswith("<!doctype html") and "coulomb" in html.lower()
    assert emps_report._repr_html_() == html
    assert "coulomb_friction" in repr(emps_report)


def test_emps_without_validation_holds_out_30_percent():
    est = emps("emps_estimation.csv")
    dt = float(np.median(np.diff(est["t"])))
    r = upright.sysid.identify(est["qm"], est["vir"], dt, model=IDIM)
    assert r.effects[0]["kind"] == "coulomb_friction"
    assert relerr(r, "validation", "after") < 0.4 * relerr(r, "validation", "before")


def first_order(u, pole=0.8, gain=0.5):
    y = np.zeros_like(u)
    for k in range(1, len(u)):
        y[k] = pole * y[k - 1] + gain * u[k - 1]
    return y


def test_clean_data_yields_no_effect():
    rng = np.random.default_rng(1)
    u = rng.uniform(-1, 1, 3000)
    y = first_order(u) + 0.01 * rng.standard_normal(u.size)
    r = upright.sysid.identify(u, y, dt=0.01)
    assert r.effects == []
    assert r.before["fit_percent"] > 95
    assert r.model["identified"]["a1"] == pytest.approx(0.8, abs=0.01)


def test_a_deadband_is_found_with_its_width():
    rng = np.random.default_rng(2)
    u = np.repeat(rng.uniform(-1, 1, 300), 7)
    drive = np.where(np.abs(u) <= 0.2, 0.0, u - 0.2 * np.sign(u))
    y = first_order(drive) + 0.002 * rng.standard_normal(u.size)
    r = upright.sysid.identify(u.tolist(), y.tolist(), 0.01)  # lists are fine
    assert r.effects[0]["kind"] == "deadband"
    assert r.effects[0]["parameters"]["width"] == pytest.approx(0.2, abs=0.03)
    only = upright.sysid.identify(u, y, 0.01, candidates=["saturation"], max_effects=1)
    assert all(e["kind"] == "saturation" for e in only.effects)


class Frame:
    """The part of the pandas DataFrame interface identify uses (pandas is optional)."""

    def __init__(self, **columns):
        self._c = {k: np.asarray(v) for k, v in columns.items()}
        self.columns = list(self._c)

    def __getitem__(self, name):
        return Column(self._c[name])


class Column:
    def __init__(self, values):
        self._v = values

    def to_numpy(self):
        return self._v


def test_a_dataframe_with_column_names():
    rng = np.random.default_rng(3)
    u = rng.uniform(-1, 1, 1000)
    y = first_order(u)
    arrays = upright.sysid.identify(u, y, 0.01)
    frame = upright.sysid.identify(Frame(t=np.arange(1000) * 0.01, cmd=u, out=y), input="cmd", output="out")
    assert frame.dt == pytest.approx(0.01)
    assert frame.before == pytest.approx(arrays.before)
    with pytest.raises(ValueError, match="no column `speed`; available columns: t, cmd, out"):
        upright.sysid.identify(Frame(t=[0, 1], cmd=[0, 1], out=[0, 1]), input="cmd", output="speed")


def test_a_pandas_dataframe():
    import pandas as pd  # in test.sh's requirements: missing, this test fails, never skips
    rng = np.random.default_rng(3)
    u = rng.uniform(-1, 1, 1000)
    df = pd.DataFrame({"u": u, "y": first_order(u)})
    r = upright.sysid.identify(df, dt=0.01)
    assert r.effects == []


@pytest.mark.parametrize(
    "args, kwargs, error, text",
    [
        (([1.0] * 100, [1.0] * 99, 0.01), {}, ValueError, "same length"),
        (([1.0] * 100, [1.0] * 100), {}, ValueError, "dt"),
        (([1.0] * 100, [1.0] * 100, -0.01), {}, ValueError, "dt"),
        ((np.r_[np.nan, np.ones(99)], np.ones(100), 0.01), {}, ValueError, "not finite"),
        ((np.ones(100), np.ones(100), 0.01), {"model": "armax"}, ValueError, "unknown model kind"),
        ((np.ones(100), np.ones(100), 0.01), {"model": "arx:na=x"}, ValueError, "whole number"),
        ((np.ones(100), np.ones(100), 0.01), {"candidates": ["stiction"]}, ValueError, "stiction"),
        ((np.ones(100), np.ones(100), 0.01), {"estimation_fraction": 1.5}, ValueError, "estimation_fraction"),
        ((np.arange(10.0), np.arange(10.0), 0.01), {}, ValueError, "too few samples"),
        ((["a"] * 100, np.ones(100), 0.01), {}, TypeError, "real numbers"),
        ((np.ones((10, 10)), np.ones(100), 0.01), {}, ValueError, "1-D"),
        ((np.ones(100),), {"dt": 0.01}, TypeError, "output y"),
    ],
)
def test_bad_input(args, kwargs, error, text):
    with pytest.raises(error, match=text):
        upright.sysid.identify(*args, **kwargs)


def test_an_input_that_does_not_excite_is_upright_error():
    with pytest.raises(upright.NotPersistentlyExcitingError, match="constant") as info:
        upright.sysid.identify(np.ones(200), np.arange(200.0), 0.01)
    assert isinstance(info.value, upright.UprightError)
    assert "input" in info.value.regressor


def test_matches_the_upright_sysid_command_on_emps():
    """The CLI (`upright sysid`, the same engine reading the CSV files) and the wheel agree to
    the last digit when both read the files' `t` columns."""
    import subprocess

    from conftest import upright_binary

    binary = upright_binary()
    est, val = emps("emps_estimation.csv"), emps("emps_validation_pulses.csv")
    frames = [Frame(t=d["t"], qm=d["qm"], vir=d["vir"]) for d in (est, val)]
    ours = upright.sysid.identify(frames[0], model=IDIM, input="qm", output="vir", validation=frames[1])
    out = Path(os.environ.get("TMPDIR", "/tmp")) / f"upright-emps-{os.getpid()}.json"
    cmd = [str(binary), "sysid", str(EMPS / "emps_estimation.csv"), "--input", "qm", "--output", "vir",
           "--model", IDIM, "--validate", str(EMPS / "emps_validation_pulses.csv"), "--json", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    cli = json.loads(out.read_text())
    out.unlink()
    assert [e["kind"] for e in ours.effects] == [e["kind"] for e in cli["effects"]]
    for dataset in ("estimation", "validation"):
        mine, theirs = ours.model["relative_error_percent"][dataset], cli["model"]["relative_error_percent"][dataset]
        assert mine == pytest.approx(theirs, rel=1e-12), dataset
    assert ours.before == pytest.approx(cli["before"], rel=1e-12)
    assert ours.after == pytest.approx(cli["after"], rel=1e-12)
