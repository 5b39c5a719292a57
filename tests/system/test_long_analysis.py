"""A long run's truth columns, metrics, verdicts and table are computed a chunk of rows at a time
from rows mapped from a file (issue: long runs). Here the rows go to the file after 400 and the
chunks are 400 rows, so a 3 s run crosses many chunk edges; what comes out must be what numpy
gives on the whole columns, and what the same run gives with every row in memory."""

from pathlib import Path

import numpy as np
import pytest

from wip_fmu.cosim import row_store
from wip_fmu.cosim.master import simulate
from wip_fmu.results import analysis, store
from wip_fmu.scenario import bind, load

PAPER = Path(__file__).parents[2] / "scenarios" / "paper.toml"


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return next(iter(fmus.values())).parent


def paper_run(fmu_dir, memory_rows: int):
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(row_store, "MEMORY_ROWS", memory_rows)
        setup = bind(load(PAPER).with_settings(step=1e-3, stop=3.0), fmu_dir)
        result = simulate(setup.system, setup.settings, setup.sources, setup.events)
        truth = analysis.truth_columns(result, setup)
        return setup, result, truth, analysis.metrics(result, setup, truth), analysis.verdicts(setup, result, truth)


def entry_time(times, inside):
    """The first time from which ``inside`` holds to the end, on the whole arrays."""
    if not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    return float(times[0] if len(outside) == 0 else times[outside[-1] + 1])


def test_chunked_analysis_is_the_analysis_of_the_whole_columns(fmu_dir, tmp_path):
    setup, result, truth, metrics, verdicts = paper_run(fmu_dir, 400)
    assert row_store.mapped(result.data) is not None and row_store.mapped(truth.blocks[0]) is not None
    t, theta_b, s = result["time"], result["plant.theta_b"], result["controller.s"]
    T_f, phi = 0.5, 0.01  # paper.toml's
    late = t >= T_f
    expected = {
        "max_abs_theta_b": np.max(np.abs(theta_b)),
        "max_abs_theta_b_after_T_f": np.max(np.abs(theta_b[late])),
        "max_abs_theta_b_after_1s": np.max(np.abs(theta_b[t >= 1.0])),
        "max_abs_u": np.max(np.abs(result["controller.u"])),
        "settling_time": entry_time(t, np.abs(theta_b) < analysis.SETTLED),
        "boundary_layer_time": entry_time(t, np.abs(s) <= phi),
    }
    for i in (1, 2):
        error = result[f"observer.tau_d{i}_hat"][late] - truth[f"truth.tau_d{i}"][late]
        expected[f"rms_tau_d{i}_error_after_T_f"] = np.sqrt(np.mean(error**2))
    for name, value in expected.items():
        assert metrics[name] == pytest.approx(value, rel=1e-12, abs=0), name
    assert expected["settling_time"] is not None and 0.1 < expected["settling_time"] < 3.0  # the entry is inside

    # the same run with every row in memory, analysed in one chunk: the same truth, metrics and verdicts
    _, whole, whole_truth, whole_metrics, whole_verdicts = paper_run(fmu_dir, 1 << 16)
    assert row_store.mapped(whole.data) is None
    assert np.array_equal(truth["truth.tau_d1"], whole_truth["truth.tau_d1"])
    assert metrics == pytest.approx(whole_metrics, rel=1e-12) and verdicts == whole_verdicts
    # paper.toml's expectations, decided on the whole columns
    assert [v.passed for v in verdicts] == [
        result.complete,
        bool(np.max(np.abs(theta_b[t >= 0.6 - 1e-12])) <= 2e-4),
        bool(np.max(np.abs(s[t >= 0.05 - 1e-12])) <= 0.01),
    ]

    # and the table written from the mapped rows is the one written from rows in memory
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(store, "CHUNK_ROWS", 333)
        chunked_csv, _ = store.write(tmp_path / "chunked", result.table.joined(truth), {})
    whole_csv, _ = store.write(tmp_path / "whole", whole.table.joined(whole_truth), {})
    assert chunked_csv.read_bytes() == whole_csv.read_bytes()
    with pytest.MonkeyPatch.context() as patch:  # and read back a chunk at a time, into a file
        patch.setattr(store, "CHUNK_ROWS", 333)
        patch.setattr(row_store, "MEMORY_ROWS", 400)
        read = store.read_table(chunked_csv)
    assert row_store.mapped(read.blocks[0]) is not None and read.rows == len(t)
    np.testing.assert_allclose(read["plant.theta_b"], theta_b, rtol=1e-11, atol=1e-15)
    assert read.columns == result.columns + truth.columns


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("time,x\n", "no rows under the header"),
        ("time,x\n" + "0,1\n" * 40 + "0,1,2\n", "line 42: 3 values for 2 columns"),
        ("time,x\n" + "0,1\n" * 40 + "0,one\n", "line 42: 'one' is not a number"),
        ("time,x\n" + "0,1\n" * 40 + "1\n", "line 42: 1 values for 2 columns"),
        ("time,x\n\n\n", "no rows under the header"),
        ("t,x\n0,1\n", "need a 'time' column first"),
    ],
)
def test_a_table_that_is_not_a_results_table_is_one_clear_error(tmp_path, monkeypatch, text, reason):
    monkeypatch.setattr(store, "CHUNK_ROWS", 16)  # the bad row is in a later chunk
    path = tmp_path / "results.csv"
    path.write_text(text)
    with pytest.raises(store.ResultsError, match=reason) as error:
        store.read_table(path)
    assert str(error.value).startswith(f"{path}: not a results table: ")
