"""upright.sysid: identification that traces residuals to the physical effect a model lacks
(``upright-sysid``, the engine of ``upright sysid``).

``identify(u, y, dt, model="arx")`` (or ``identify(df, input=..., output=...)`` on a pandas
DataFrame; pandas is not required) returns a ``Report``: ``.effects``, ``.before``, ``.after``,
``.model`` as dicts, ``.to_json()`` (the DESIGN.md report) and ``.html()``.

Example
-------
>>> import numpy as np, upright
>>> u = np.sin(np.arange(2000) * 0.02) * 2
>>> drive = np.where(np.abs(u) <= 0.3, 0.0, u - 0.3 * np.sign(u))  # a deadband of 0.3
>>> y = np.zeros(2000)
>>> for k in range(1, 2000): y[k] = 0.9 * y[k - 1] + 0.1 * drive[k - 1]
>>> report = upright.sysid.identify(u, y, dt=0.01)
>>> report.effects[0]["kind"]
'deadband'
"""

from ._upright import sysid as _sysid

Report = _sysid.Report
identify = _sysid.identify

__all__ = ["Report", "identify"]


def _report(state: bytes) -> Report:
    """Unpickles a ``Report`` (see ``Report.__reduce__``): every field and plotted series, bit
    for bit."""
    return Report._from_state(state)
