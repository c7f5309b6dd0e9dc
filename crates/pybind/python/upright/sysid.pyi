"""Type stubs of ``upright.sysid``: identification that traces residuals to the physical effect
a model lacks."""

from typing import Any, Dict, List, Optional, Sequence, Tuple, TypedDict

import numpy.typing as npt
from typing_extensions import final

__all__ = ["Report", "identify"]

class Fit(TypedDict):
    fit_percent: float
    """100 (1 - ||y - ŷ|| / ||y - mean y||) on the validation data."""
    rmse: float

class Effect(TypedDict):
    kind: str
    """``deadband``, ``saturation``, ``input_delay``, ``coulomb_friction``,
    ``asymmetric_friction``, ``backlash``, ``output_offset``, ``output_saturation``,
    ``input_curve``, ``quantization`` or ``outliers``."""
    parameters: Dict[str, float]
    """By kind: ``width`` (deadband, backlash), ``limit`` (saturation), ``samples``
    (input_delay), ``level`` (coulomb_friction, with ``intercept`` on an ARX model),
    ``viscous_negative``, ``viscous_positive`` and ``level`` (asymmetric_friction), ``value``
    (output_offset), ``high`` and/or ``low`` (output_saturation), ``quadratic`` and ``cubic``
    (input_curve: f(u) = u + quadratic u² + cubic u³), ``step`` (quantization), ``count``
    (outliers)."""
    evidence: Dict[str, Any]
    """``delta_bic`` (of the held-out innovation: free-run error whitened by an AR noise
    model), the fit and RMSE before and after, the round's other ``candidates``."""

@final
class Report:
    """What ``identify`` found. ``to_json()`` also carries ``noise`` (the residual's tails:
    gaussian or heavy_tailed, with its kurtosis), ``implausible`` (candidates refused for an
    unphysical parameter) and ``unexplained`` (null, or what the final model's error still
    follows when no catalogue effect explains it).

    Noise-free data of exactly the declared model: nothing to add, nothing unexplained.

    >>> import json
    >>> u = np.sin(np.arange(500) * 0.37)
    >>> r = upright.sysid.identify(u, np.r_[0.0, 0.5 * u[:-1]], dt=0.01)
    >>> r.samples, r.effects, json.loads(r.to_json())["unexplained"]
    (500, [], None)
    """

    @property
    def effects(self) -> List[Effect]:
        """Effects found, most important first (empty: the declared model explains the data)."""
    @property
    def before(self) -> Fit:
        """The declared model on the validation data."""
    @property
    def after(self) -> Fit:
        """The final model (declared + effects) on the validation data."""
    @property
    def model(self) -> Dict[str, Any]:
        """Declared and identified parameters (``idim``: also ``relative_error_percent``)."""
    @property
    def residual(self) -> Dict[str, Any]: ...
    @property
    def data(self) -> Dict[str, Any]: ...
    @property
    def samples(self) -> int: ...
    @property
    def dt(self) -> float: ...
    def to_json(self) -> str:
        """The DESIGN.md JSON report."""
    def html(self) -> str:
        """A self-contained HTML page (also shown inline by Jupyter)."""
    def _repr_html_(self) -> str: ...
    def __copy__(self) -> "Report": ...
    def __deepcopy__(self, memo: Any) -> "Report":
        """The same report, fields and plots, bit for bit (so is a pickled one)."""
    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]:
        """``(upright.sysid._report, (state,))``: every field and plotted series as bytes."""
    @staticmethod
    def _from_state(state: bytes) -> "Report": ...

def _report(state: bytes) -> Report:
    """Unpickles a ``Report`` (see ``Report.__reduce__``)."""

def identify(
    u: Any,
    y: Optional[npt.ArrayLike] = None,
    dt: Optional[float] = None,
    model: str = "arx",
    *,
    input: str = "u",
    output: str = "y",
    validation: Any = None,
    estimation_fraction: float = 0.7,
    candidates: Optional[Sequence[str]] = None,
    max_effects: int = 4,
    input_unit: Optional[str] = None,
    output_unit: Optional[str] = None,
) -> Report:
    """Fits ``model`` (``"arx"``, ``"arx:na=2,nb=2,nk=1"``, ``"idim:gain=G"``...) from input
    ``u`` to output ``y`` sampled every ``dt`` s, traces what it lacks, reports before/after.

    ``u`` may instead be a pandas DataFrame, with ``input=`` / ``output=`` naming its columns
    (and its ``t`` column as time when ``dt`` is omitted); or an upright MCAP log, as a path
    (``str`` or ``os.PathLike``, read as ``upright sysid`` reads it) or as the dict
    ``upright.log.read`` returns, with ``input=`` / ``output=`` naming ``channel.field`` columns
    (``"command.applied_pwm_left"``; resampled to ``dt`` when given). ``validation``: a
    ``(u, y)`` pair or a DataFrame; without it the last 30 % validate. ``input_unit`` /
    ``output_unit``: the units the HTML report's axes print (default: a trailing ``(unit)`` or
    ``[unit]`` of the column name, else "units of <column>"; time axes are in s).

    >>> u = np.repeat(np.random.default_rng(0).uniform(-1, 1, 300), 7)
    >>> drive = np.where(abs(u) <= 0.2, 0, u - 0.2 * np.sign(u))
    >>> y = np.zeros_like(u)
    >>> for k in range(1, len(u)): y[k] = 0.8 * y[k - 1] + 0.5 * drive[k - 1]
    >>> upright.sysid.identify(u, y, dt=0.01).effects[0]["kind"]
    'deadband'
    """
