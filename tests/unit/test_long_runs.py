"""What keeps long runs cheap: the table written in chunks, the figures drawn from envelopes."""

import hashlib
import io

import numpy as np

from wip_fmu import results
from wip_fmu.plots import envelope


def test_a_table_written_in_chunks_is_the_table_written_at_once(tmp_path):
    data = np.random.default_rng(1).normal(size=(2 * results.CHUNK_ROWS + 7, 3))
    expected = io.StringIO()
    np.savetxt(expected, data, delimiter=",", header="time,a,b", comments="", fmt="%.12g")
    with open(tmp_path / "t.csv", "wb") as file:
        sha256 = results.write_csv(file, ["time", "a", "b"], data)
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
    from wip_fmu.cosim.recording import MEMORY_ROWS, Rows, column, mapped, release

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
    from wip_fmu.cosim.recording import Rows, mapped

    rows = Rows(2)
    rows.append([1.0, 2.0])
    assert mapped(rows.array()) is None and rows.array().tolist() == [[1.0, 2.0]]
