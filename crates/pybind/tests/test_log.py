"""upright.log: MCAP logs written by the runtime's own writer, read back as numpy arrays."""

import numpy as np
import pytest

import upright
import upright.log


@pytest.fixture
def log_path(tmp_path):
    path = tmp_path / "run.mcap"
    assert upright.log._write_test_log(str(path), 250) == 250
    return path


def test_reads_every_cycle_back(log_path):
    log = upright.log.read(log_path)  # a pathlib.Path is fine
    assert set(log) >= {"/sensors", "/estimate", "/command", "/timing"}
    s = log["/sensors"]
    assert list(s) == ["t", "pitch", "rate", "pitch_fresh", "rate_fresh"]
    assert s["pitch"].shape == (250,) and s["pitch"].dtype == np.float64
    np.testing.assert_allclose(s["pitch"], 0.001 * np.arange(250))
    np.testing.assert_allclose(np.diff(s["t"]), 0.005)
    assert s["pitch_fresh"].dtype == bool and s["pitch_fresh"].all()
    np.testing.assert_array_equal(s["rate_fresh"], np.arange(250) % 2 == 0)
    c = log["/command"]
    np.testing.assert_allclose(c["applied_u"], -0.5 * s["pitch"])
    assert c["enabled"].all()
    np.testing.assert_array_equal(log["/timing"]["cycle"], np.arange(250))
    assert log["/estimate"]["rate"].shape == (250,)


def test_metadata(log_path):
    meta = upright.log.metadata(str(log_path))
    assert meta["upright.summary"]["records"] == "250"
    assert meta["upright.summary"]["dropped"] == "0"
    assert meta["upright.effects"]["effects.json"] == "[]"
    assert meta["truncated"] is None
    assert meta["warnings"] == []


def test_a_file_cut_short_reads_what_is_intact(log_path, tmp_path):
    data = log_path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) - 60])
    log = upright.log.read(cut)
    assert log["/sensors"]["pitch"].shape[0] <= 250
    assert upright.log.metadata(cut)["truncated"] is not None


def test_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.mcap"):
        upright.log.read(tmp_path / "nope.mcap")
    junk = tmp_path / "junk.mcap"
    junk.write_text("not a log")
    with pytest.raises(ValueError, match="not an MCAP file"):
        upright.log.read(junk)
    with pytest.raises(TypeError):
        upright.log.read(42)
    with pytest.raises(OSError):
        upright.log._write_test_log(str(tmp_path), 3)  # a directory


def test_a_corrupted_or_empty_log_is_a_value_error_naming_the_file_and_offset(log_path, tmp_path):
    good = log_path.read_bytes()
    # The header record is at byte 8; its length field (bytes 9..17) set to u64::MAX.
    huge = tmp_path / "huge.mcap"
    huge.write_bytes(good[:9] + b"\xff" * 8 + good[17:])
    for read in (upright.log.read, upright.log.metadata):
        with pytest.raises(ValueError, match=r"huge\.mcap: corrupt log at byte 8: .*18446744073709551615"):
            read(huge)
    flipped = bytearray(good)
    flipped[len(good) // 2] ^= 0x10
    flip = tmp_path / "flip.mcap"
    flip.write_bytes(bytes(flipped))
    with pytest.raises(ValueError, match=r"flip\.mcap: corrupt log at byte \d+"):
        upright.log.read(flip)
    for name, data in (("empty.mcap", b""), ("magic.mcap", good[:8])):
        path = tmp_path / name
        path.write_bytes(data)
        with pytest.raises(ValueError, match=rf"{name}: empty log \({len(data)} bytes\)"):
            upright.log.read(path)


def test_reads_a_log_of_the_real_loop(tmp_path):
    """`upright run` (the root binary, when built) writes the log; the wheel reads every cycle."""
    import subprocess
    from pathlib import Path

    from conftest import upright_binary

    repo = Path(__file__).resolve().parents[3]
    binary = upright_binary()
    cmd = [str(binary), "run", "--robot", str(repo / "robots" / "bbot.toml"), "--duration", "1",
           "--seed", "7", "--log", str(tmp_path)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=repo)
    assert done.returncode == 0, f"upright run failed: {done.stderr[-500:]}"
    (path,) = tmp_path.glob("*.mcap")
    log = upright.log.read(path)
    meta = upright.log.metadata(path)
    cycles = int(meta["upright.summary"]["records"])
    assert cycles > 0 and meta["upright.summary"]["dropped"] == "0"
    for topic in ("/sensors", "/estimate", "/command", "/timing"):
        assert log[topic]["t"].shape == (cycles,), topic
    assert "applied_pwm_left" in log["/command"] and "pitch" in log["/sensors"]
    np.testing.assert_array_equal(log["/timing"]["cycle"], np.arange(cycles))
    assert np.all(np.diff(log["/sensors"]["t"]) > 0)
    assert "pwm_left" in meta["upright.config"]["robot.toml"]  # the robot config rides along
    assert meta["upright.effects"]["effects.json"].startswith("[")


def test_the_official_mcap_reader_reads_the_zstd_log(log_path):
    """The runtime writes protobuf messages in zstd chunks; the official `mcap` reader (PyPI)
    inflates them, `protobuf` builds the message class from the FileDescriptorSet in the file,
    and every message upright.log.read finds comes back with the same values."""
    pytest.importorskip("google.protobuf")
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    from mcap.reader import make_reader

    with open(log_path, "rb") as f:
        reader = make_reader(f)
        chunks = reader.get_summary().chunk_indexes
        assert chunks and {c.compression for c in chunks} == {"zstd"}
        pitch = []
        for schema, channel, message in reader.iter_messages(topics=["/sensors"]):
            assert (schema.encoding, channel.message_encoding) == ("protobuf", "protobuf")
            pool = descriptor_pool.DescriptorPool()
            for file in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
                pool.Add(file)
            cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
            pitch.append(cls.FromString(message.data).pitch)
    np.testing.assert_array_equal(pitch, upright.log.read(log_path)["/sensors"]["pitch"])
