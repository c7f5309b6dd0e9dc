"""The wheel's published metadata (#16): summary, licence, classifiers, README as description.

Read from the built wheel file itself (``UPRIGHT_WHEEL``, set by test.sh) when given, else from
the installed distribution, which pip copies verbatim from the wheel.
"""

import email.parser
import importlib.metadata
import os
import zipfile
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
PYBIND = HERE.parent
REPO = PYBIND.parent.parent


def _wheel_files():
    """The wheel's .dist-info files by name relative to the dist-info directory."""
    wheel = os.environ.get("UPRIGHT_WHEEL")
    if wheel:
        with zipfile.ZipFile(wheel) as z:
            infos = [n for n in z.namelist() if ".dist-info/" in n]
            return {n.split(".dist-info/", 1)[1]: z.read(n).decode() for n in infos}
    dist = importlib.metadata.distribution("upright")
    return {str(f).split(".dist-info/", 1)[1]: f.read_text() for f in dist.files if ".dist-info/" in str(f)}


@pytest.fixture(scope="module")
def wheel():
    return _wheel_files()


@pytest.fixture(scope="module")
def metadata(wheel):
    return email.parser.Parser().parsestr(wheel["METADATA"])


def test_metadata_summary_and_licence(metadata):
    assert metadata["Name"] == "upright"
    assert metadata["Summary"].startswith("Control design, Kalman filtering")
    # PEP 639 (core metadata 2.4): the SPDX expression, not a free-text License field.
    assert metadata["Metadata-Version"] == "2.4"
    assert metadata["License-Expression"] == "MIT OR Apache-2.0"
    assert sorted(metadata.get_all("License-File")) == ["LICENSE-APACHE", "LICENSE-MIT"]
    assert metadata["Requires-Python"] == ">=3.9"


def test_metadata_licence_texts_are_the_repositorys(wheel):
    for name in ("LICENSE-MIT", "LICENSE-APACHE"):
        assert wheel[f"licenses/{name}"] == (REPO / name).read_text(), name
    assert "Copyright (c) 2026 the upright authors" in wheel["licenses/LICENSE-MIT"]
    assert "Apache License\n                           Version 2.0, January 2004" in wheel["licenses/LICENSE-APACHE"]


def test_metadata_classifiers(metadata):
    classifiers = set(metadata.get_all("Classifier"))
    for c in (
        "Programming Language :: Rust",
        "Programming Language :: Python :: 3",
        "Programming Language :: Python :: Implementation :: CPython",
        "Topic :: Scientific/Engineering",
        "Typing :: Typed",
    ):
        assert c in classifiers, c
    # With a License-Expression, PEP 639 deprecates licence classifiers: none may contradict it.
    assert not [c for c in classifiers if c.startswith("License ::")]


def test_metadata_long_description_is_the_readme(metadata):
    assert metadata["Description-Content-Type"].startswith("text/markdown")
    readme = (PYBIND / "README.md").read_text()
    assert metadata.get_payload().strip() == readme.strip()
