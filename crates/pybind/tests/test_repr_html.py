"""Notebook display (#16): a GainCheck shows itself as an HTML table."""

import numpy as np

import upright


def test_gain_check_html_table():
    A, B = [[0, 1], [0, 0]], [[0], [1]]
    good = upright.check_gain(A, B, [[1, 3**0.5]])._repr_html_()
    assert good.startswith("<table>") and good.endswith("</table>")
    assert "<th style=\"text-align:left\">stable (u = −Kx)</th><td>yes</td>" in good
    # The poles of A - BK, -sqrt(3)/2 +- j/2.
    assert good.count("j") >= 2 and "−0.8660254037844386" in good.replace("-", "−")
    bad = upright.check_gain(A, B, [[-1, -2]], dt=0.1)._repr_html_()
    assert "<td>no</td>" in bad and "sample time (s)</th><td>0.1</td>" in bad
    assert "spectral radius" in bad
