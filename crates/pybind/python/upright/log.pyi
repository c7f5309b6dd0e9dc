"""Type stubs of ``upright.log``: upright's MCAP logs as numpy arrays."""

import os
from typing import Any, Dict, Optional, Union

__all__ = ["read", "metadata"]

_Path = Union[str, "os.PathLike[str]"]

def read(path: _Path) -> Dict[str, Dict[str, Any]]:
    """``{topic: {field: array}}``: float64 for numbers, bool for flags, lists of str for text.

    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "run.mcap")
    >>> upright.log._write_test_log(path, 10)
    10
    >>> upright.log.read(path)["/sensors"]["pitch"].shape
    (10,)
    """

def metadata(path: _Path) -> Dict[str, Optional[Any]]:
    """Metadata records ``{name: {key: text}}`` and ``"truncated"`` (reason or ``None``)."""

def _write_test_log(path: _Path, cycles: int) -> int:
    """Writes a synthetic 200 Hz log with the runtime's writer; returns the records written."""
