"""What keeps long runs cheap: the table written in chunks, the figures drawn from envelopes."""

import hashlib
import io

import numpy as np

from wip_fmu.cosim.row_store import Table
from wip_fmu.results import store
from wip_fmu.results.plots import envelope


def test_a_table_written_in_chunks_is_the_table_written_at_once(tmp_path):
    data = np.random.default_rng(1).normal(size=(2 * store.CHUNK_ROWS + 7, 3))
    expected = io.StringIO()
    np.savetxt(expected, data, delimiter=",", header="time,a,b", comments="", fmt="%.12g")
    with open(tmp_path / "t.csv", "wb") as file:
        sha256 = store.write_csv(file, Table(["time", "a", "b"], [data[:, :1], data[:, 1:]]))
    written = (tmp_path / "t.csv").read_bytes()
    assert written == expected.getvalue().encode() and sha256 == hashlib.sha256(written).hexdigest()


def test_an_envelope_keeps_every_extreme_and_few_points():
    time = np.linspace(0.0, 1000.0, 1_000_001)
    values = np.sin(time)
    values[123_457] = 50.0  # a spike between two columns' worth of points
    values[987_654] = -60.0
    t, v = envelope(time, values, columns=2000)
    assert len(v) == 4000 and np.all(np.diff(t) >= 0)
    assert v.max() == 50.0 and v.min() == -60.0
    # each slice of 500 points draws as its own minimum and maximum
    first = values[:500]
    assert sorted(v[:2]) == [first.min(), first.max()]
    short_t, short_v = envelope(time[:100], values[:100])
    assert np.array_equal(short_v, values[:100]) and np.array_equal(short_t, time[:100])


def test_rows_beyond_memory_go_to_a_file_and_read_back_the_same():
    from wip_fmu.cosim.row_store import MEMORY_ROWS, Rows, column, mapped, release

    expected = np.random.default_rng(2).normal(size=(2 * MEMORY_ROWS + 5, 3))
    rows = Rows(3)
    for values in expected:
        rows.append(list(values))
    data = rows.array()
    assert mapped(data) is not None and np.array_equal(data, expected)
    assert np.array_equal(column(data, 1), expected[:, 1])
    release(data)  # the pages come back from the file when read again
    assert np.array_equal(data[-1], expected[-1])


def test_a_short_run_keeps_its_rows_in_memory():
    from wip_fmu.cosim.row_store import Rows, mapped

    rows = Rows(2)
    rows.append([1.0, 2.0])
    assert mapped(rows.array()) is None and rows.array().tolist() == [[1.0, 2.0]]


def test_an_envelope_fed_in_chunks_is_the_envelope_of_the_whole_series():
    from wip_fmu.results.plots import Envelope

    rng = np.random.default_rng(3)
    time = np.arange(1_000_003) * 1e-3
    values = rng.normal(size=len(time))
    values[rng.integers(len(time), size=20)] = np.nan  # a NaN is skipped, not drawn as the extreme
    whole_t, whole_v = envelope(time, values)
    chunked = Envelope(len(values))
    start = 0
    for size in [1, 7, 499, 65_536, 3, *[70_000] * 14, 10**6]:
        chunked.add(time[start : start + size], values[start : start + size])
        start += size
    t, v = chunked.points()
    assert start >= len(values) and np.array_equal(t, whole_t) and np.array_equal(v, whole_v, equal_nan=True)


def test_rows_extended_by_blocks_and_read_in_chunks_are_the_rows(monkeypatch):
    from wip_fmu.cosim import row_store

    monkeypatch.setattr(row_store, "MEMORY_ROWS", 100)
    expected = np.random.default_rng(4).normal(size=(1234, 2))
    rows = row_store.Rows(2)
    for start in range(0, len(expected), 77):  # blocks that straddle the buffer's end
        rows.extend(expected[start : start + 77])
    data = rows.array()
    assert row_store.mapped(data) is not None and np.array_equal(data, expected)
    table = row_store.Table(["a", "b", "c"], [data, expected[:, :1]])
    chunks = list(table.chunks(["c", "a"]))
    assert [len(c["a"]) for c in chunks] == [100] * 12 + [34]
    assert np.array_equal(np.concatenate([c["a"] for c in chunks]), expected[:, 0])
    assert np.array_equal(np.concatenate([c["c"] for c in chunks]), expected[:, 0])
    assert np.array_equal(table["b"], expected[:, 1]) and table.rows == 1234 and list(table) == ["a", "b", "c"]


def test_large_buffers_are_given_back_on_glibc():
    import platform

    from wip_fmu.cosim.heap import give_back_large_buffers

    assert give_back_large_buffers() is (platform.libc_ver()[0] == "glibc")


def test_the_spill_file_of_a_long_run_has_no_name_to_leave_behind(tmp_path, monkeypatch):
    """Rows beyond memory go to an anonymous temporary file (no entry in TMPDIR even while it is
    open): a run that a timeout or kill -9 ends leaves nothing there."""
    import tempfile

    from wip_fmu.cosim import row_store

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.setattr(row_store, "MEMORY_ROWS", 8)
    rows = row_store.Rows(2)
    for i in range(100):
        rows.append([float(i), 2.0 * i])
    assert rows.file is not None and list(tmp_path.iterdir()) == []
    assert rows.array()[-1].tolist() == [99.0, 198.0]
