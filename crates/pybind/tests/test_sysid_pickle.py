"""Identification reports pickle and copy (#16): the copy has every field, plotted series and
unit of the original, bit for bit, and renders the same page."""

import copy
import pickle

import numpy as np
import pytest

import upright.sysid
from test_sysid import IDIM, emps
from test_sysid_html import deadband_data

FIELDS = ("effects", "before", "after", "model", "residual", "data", "samples", "dt")


def _deadband_report():
    u, y = deadband_data()
    return upright.sysid.identify(u, y, dt=0.01, input_unit="V", output_unit="rad/s")


def _emps_report():
    est, val = emps("emps_estimation.csv"), emps("emps_validation_pulses.csv")
    dt = float(np.median(np.diff(est["t"])))
    return upright.sysid.identify(
        est["qm"], est["vir"], dt, model=IDIM, input="qm", output="vir", validation=(val["qm"], val["vir"])
    )


@pytest.mark.parametrize("make", [_deadband_report, _emps_report], ids=["arx deadband", "emps idim"])
def test_a_report_pickles_and_copies_bit_for_bit(make):
    report = make()
    assert report.effects, "the data hold an effect, so the report has plots of it"
    state = pickle.dumps(report)
    for other in (pickle.loads(state), copy.deepcopy(report), copy.copy(report)):
        assert type(other) is upright.sysid.Report and other is not report
        for field in FIELDS:
            assert getattr(other, field) == getattr(report, field), field
        # The JSON writes each float in its shortest exact form, the page holds every plot.
        assert other.to_json() == report.to_json()
        assert other.html() == report.html() and other._repr_html_() == report._repr_html_()
        assert repr(other) == repr(report)
        # The whole state, plots included, saves to the same bytes: equal bit for bit.
        assert pickle.dumps(other) == state


def test_a_state_that_is_not_a_report_is_a_value_error():
    with pytest.raises(ValueError, match="not a saved upright.sysid.Report"):
        upright.sysid._report(b"\x01\x02")
