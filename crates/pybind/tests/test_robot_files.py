"""The robot files the wheel ships (``upright/robots/``, what ``Bbot()`` and ``Doggo()`` are
simulated from, so that the installed package needs no checkout) are the repository's
``robots/`` files byte for byte: a change to one without the other fails here."""

from pathlib import Path

import pytest

import upright

ROBOTS = Path(__file__).resolve().parents[3] / "robots"
SHIPPED = ["bbot.toml", "bbot.urdf", "doggo.toml", "doggo.urdf"]


@pytest.mark.parametrize("name", SHIPPED)
def test_the_shipped_robot_files_are_the_repositorys(name):
    shipped = Path(upright.__file__).parent / "robots" / name
    assert shipped.is_file(), f"{shipped}: the wheel lacks it"
    assert shipped.read_bytes() == (ROBOTS / name).read_bytes(), (
        f"crates/pybind/python/upright/robots/{name} differs from robots/{name}: copy the robot file over"
    )


def test_the_builtin_robots_run_from_the_shipped_files():
    # The same file a Robot(path) reads, with the class's own keywords (80 Hz, no scenario).
    shipped = Path(upright.__file__).parent / "robots" / "bbot.toml"
    bot, from_file = upright.sim.Bbot(), upright.sim.Robot(str(shipped))
    assert bot.state_names == from_file.state_names and bot.sensor_names == from_file.sensor_names
    assert bot.actuator_names == from_file.actuator_names
    assert bot.dt == pytest.approx(1 / 80) and from_file.dt == pytest.approx(1 / 1000)
