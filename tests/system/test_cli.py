"""The command line: what `run` writes, its exit codes, `list`, `plot`, and one-line errors."""

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from wip_fmu.cli import main
from wip_fmu.locations import find
from wip_fmu.results.store import read

SCENARIO_DIR = Path(__file__).parents[2] / "scenarios"
FIGURES = ("overview", "figure4_control", "figure5_angles", "figure6_rates", "figure7_disturbance", "figure8_sliding")


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return str(next(iter(fmus.values())).parent)


@pytest.fixture(scope="module")
def paper_run(fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    code = main(
        [
            "run",
            str(SCENARIO_DIR / "paper.toml"),
            "-o",
            str(out),
            "--step",
            "1e-4",
            "--stop",
            "1.5",
            "--plot",
            "--fmus",
            fmu_dir,
            "-q",
        ]
    )
    return code, out


@pytest.mark.slow
def test_run_writes_the_table_the_summary_and_the_figures(paper_run, fmu_dir):
    code, out = paper_run
    assert code == 0
    columns = read(out / "results.csv")
    assert list(columns)[0] == "time"
    for name in (
        "plant.theta_b",
        "observer.tau_d1_hat",
        "controller.u",
        "controller.s",
        "plant.tau_ex",
        "truth.tau_d1",
    ):
        assert name in columns
    assert columns["time"][-1] == pytest.approx(1.5) and len(columns["time"]) == 1501
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["complete"] and summary["passed"]
    assert summary["scenario"]["settings"]["step"] == 1e-4 and summary["scenario"]["name"] == "paper"
    assert summary["results"]["sha256"] == hashlib.sha256((out / "results.csv").read_bytes()).hexdigest()
    for name, model in (("plant", "WipPlant"), ("observer", "WipObserver"), ("controller", "WipController")):
        assert summary["fmus"][name]["guid"] == read_model_description(f"{fmu_dir}/{model}.fmu").guid
    assert {"wip-fmu", "fmpy", "pythonfmu", "numpy", "python"} <= set(summary["versions"])
    metrics = summary["metrics"]
    assert metrics["fell"] is False and metrics["max_abs_theta_b"] == pytest.approx(0.1745, abs=1e-4)
    assert metrics["max_abs_u"] == pytest.approx(np.max(np.abs(columns["controller.u"])))
    for stem in FIGURES:
        assert (out / f"{stem}.png").stat().st_size > 10_000


def test_run_prints_the_verdicts(fmu_dir, tmp_path, capsys):
    main(
        [
            "run",
            str(SCENARIO_DIR / "paper.toml"),
            "-o",
            str(tmp_path),
            "--stop",
            "0.7",
            "--step",
            "1e-4",
            "--fmus",
            fmu_dir,
            "-q",
        ]
    )
    printed = capsys.readouterr().out
    assert "paper: completed at t = 0.7 s, 7000 steps" in printed
    assert "pass: does not fall" in printed and "pass: |plant.theta_b| <= 0.0002 for t >= 0.6 s" in printed


def test_a_fall_is_reported_and_its_results_kept(fmu_dir, tmp_path, capsys):
    code = main(
        ["run", str(SCENARIO_DIR / "cannot_hold.toml"), "-o", str(tmp_path), "--step", "1e-3", "--fmus", fmu_dir, "-q"]
    )
    printed = capsys.readouterr().out
    assert code == 0  # the scenario expects the fall
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "discarded" and not summary["complete"]
    assert "reached the ground" in summary["message"] and "plant" in summary["message"]
    columns = read(tmp_path / "results.csv")
    assert columns["time"][-1] == pytest.approx(summary["stop_time"])
    assert summary["stop_time"] < 5.0
    assert abs(columns["plant.theta_b"][-1]) > 1.0
    assert "discarded at t = " in printed and "pass: falls" in printed


def test_an_unexpected_fall_fails_the_run(fmu_dir, tmp_path, capsys):
    scenario = tmp_path / "weak.toml"
    scenario.write_text(
        "[simulation]\nstop = 3.0\nstep = 1e-3\n[controller]\nu_max = 100.0\n"
        "[[disturbance]]\nkind = 'step'\ntime = 0.0\nvalue = 200.0\n"
    )
    assert main(["run", str(scenario), "-o", str(tmp_path / "out"), "--fmus", fmu_dir, "-q"]) == 1
    assert "FAIL: does not fall" in capsys.readouterr().out
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["passed"] is False


@pytest.mark.parametrize(
    "args, reason",
    [
        (["run", "nowhere.toml"], "nowhere.toml: no such scenario file"),
        (["run", str(SCENARIO_DIR / "paper.toml"), "--step", "-1"], "--step: must be > 0"),
        (["run", str(SCENARIO_DIR / "paper.toml"), "--stop", "0"], "--stop: must be after the start"),
        (["plot", "nowhere.csv"], "nowhere.csv: no such results file"),
        (["list", "nowhere"], "nowhere: no such folder"),
    ],
)
def test_user_errors_are_one_line_and_exit_2(args, reason, fmu_dir, tmp_path, capsys):
    extra = ["--fmus", fmu_dir, "-o", str(tmp_path / "out")] if args[0] == "run" else []
    assert main(args + extra) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and reason in err and err.startswith(f"wip-fmu {args[0]}: ")
    assert not (tmp_path / "out").exists()


def test_a_bad_scenario_leaves_earlier_results_alone(paper_run, fmu_dir, tmp_path):
    _, out = paper_run
    before = (out / "results.csv").read_bytes()
    bad = tmp_path / "bad.toml"
    bad.write_text("[controller]\nk_p = 1.0\n")
    assert main(["run", str(bad), "-o", str(out), "--fmus", fmu_dir, "-q"]) == 2
    assert (out / "results.csv").read_bytes() == before
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


def test_the_installed_command_gives_no_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[simulation]\nstep = 'fast'\n")
    done = subprocess.run(
        [sys.executable, "-m", "wip_fmu.cli", "run", str(bad)], capture_output=True, text=True, cwd=tmp_path
    )
    assert done.returncode == 2
    assert done.stderr == f"wip-fmu run: {bad}: simulation.step: must be a number, got a string 'fast'\n"
    assert not (tmp_path / "results").exists() and not (tmp_path / "fmus").exists()


def test_list_gives_each_scenario_with_its_description(capsys):
    assert main(["list", str(SCENARIO_DIR)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(list(SCENARIO_DIR.glob("*.toml")))
    paper = next(line for line in lines if line.startswith("paper "))
    assert "Section V" in paper


def test_plot_redraws_the_figures_of_a_table(paper_run, tmp_path, capsys):
    _, out = paper_run
    assert main(["plot", str(out / "results.csv"), "-o", str(tmp_path)]) == 0
    for stem in FIGURES:
        assert (tmp_path / f"{stem}.png").is_file()
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x\n0,1\n")
    assert main(["plot", str(bad)]) == 2
    assert "need a 'time' column first" in capsys.readouterr().err


def test_the_output_interval_from_the_command_line(fmu_dir, tmp_path, capsys):
    code = main(
        ["run", str(SCENARIO_DIR / "paper.toml"), "-o", str(tmp_path), "--stop", "1.0", "--output-interval", "0.01"]
        + ["--fmus", fmu_dir, "-q"]
    )
    assert code == 0
    assert read(tmp_path / "results.csv")["time"].tolist() == pytest.approx([k * 0.01 for k in range(101)])
    code = main(["run", str(SCENARIO_DIR / "paper.toml"), "--output-interval", "1e-5", "--fmus", fmu_dir])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--output-interval: must be >= step (0.0001 s), got 1e-05" in err


def test_run_animate_draws_the_run_to_its_fall(fmu_dir, tmp_path):
    """cannot_hold.toml falls: animation.gif has a frame every 40 ms of the run and one at its end,
    and the last frame (the body on the ground, in red) is not the one before it."""
    from PIL import Image

    from wip_fmu.results.animation import frame_times

    code = main(
        ["run", str(SCENARIO_DIR / "cannot_hold.toml"), "-o", str(tmp_path), "--animate", "--fmus", fmu_dir, "-q"]
    )
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert code == 0 and summary["metrics"]["fell"] and summary["fmus"]["plant"]["parameters"]["r"] > 0
    times = frame_times(0.0, summary["stop_time"])
    assert times[-1] == summary["stop_time"]
    with Image.open(tmp_path / "animation.gif") as gif:
        assert gif.n_frames == len(times)
        gif.seek(gif.n_frames - 1)
        last = np.asarray(gif.convert("RGB"))
    red = (last[..., 0] > 180) & (last[..., 1] < 80) & (last[..., 2] < 80)
    assert red.sum() > 500  # the fallen body and its label


def test_list_gives_the_shipped_scenarios_then_the_sweeps_but_no_sweep_base(capsys):
    assert main(["list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    names = [line.split()[0] for line in lines]
    sweeps = [line.split()[1] for line in lines if line.startswith("sweep ")]
    assert sweeps == ["computation_delay", "controller_rate", "lqr_vs_tsmc", "mass_mismatch_mc", "sampling_rate"]
    assert "paper" in names and "comparison_base" not in names and names.index("paper") < names.index("sweep")
    for name in sweeps:  # each is what `wip-fmu sweep NAME` finds
        assert find(name, "sweeps").stem == name


def test_every_help_is_plain_text_and_the_top_level_names_every_exit_status(capsys):
    """No reST markup from the docstrings (double backticks, :func: roles) in any command's --help;
    the top-level help names every exit status of the one table (cli/exits.py)."""
    from wip_fmu.cli.exits import Exit
    from wip_fmu.cli.parser import parser

    commands = [None, *parser()._subparsers._group_actions[0].choices]  # type: ignore[union-attr]
    for command in commands:
        with pytest.raises(SystemExit):
            main([command, "--help"] if command else ["--help"])
        text = capsys.readouterr().out
        assert "``" not in text and ":func:" not in text and ":mod:" not in text, (command, text)
        if command is None:
            assert all(f" {int(status)} " in " ".join(text.split()) for status in Exit), text
