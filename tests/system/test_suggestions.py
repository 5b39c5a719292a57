"""A mistyped name gets the closest one it could be, in the one line of its refusal: an option of
the command (in that command's usage, not the top level's), a shipped scenario, a component's
variable in --set, a recorded variable in an expectation."""

from __future__ import annotations

from pathlib import Path

import pytest

from wip_fmu.cli import main

ROOT = Path(__file__).parents[2]


def refused(capsys, *argv: str) -> tuple[int, str]:
    capsys.readouterr()
    try:
        code = main(list(argv))
    except SystemExit as ended:  # argparse's usage errors
        code = int(ended.code or 0)
    return code, capsys.readouterr().err


def test_an_unknown_option_gets_its_commands_usage_and_the_closest_option(capsys):
    code, err = refused(capsys, "run", "paper", "--stop-time", "1")
    assert code == 2 and "usage: wip-fmu run" in err
    assert (
        err.strip().splitlines()[-1]
        == "wip-fmu run: error: unrecognized arguments: --stop-time 1 (did you mean '--stop'?)"
    )


def test_a_scenario_file_that_is_not_there_points_at_the_shipped_one(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, err = refused(capsys, "run", "paper.toml")
    assert (
        code == 2 and "paper.toml: no such scenario file (a shipped scenario has that name: wip-fmu run paper)" in err
    )
    code, err = refused(capsys, "run", "papr.toml")
    assert code == 2 and "(did you mean 'paper'?)" in err


@pytest.mark.parametrize(
    "extra, toml, expected",
    [
        (["--set", "plant.mb=90"], "", "plant.mb: WipPlant ('plant') has no variable 'mb' (did you mean 'm_b'?)"),
        (["--set", "plnt.m_b=90"], "", "plnt: unknown key (did you mean 'plant'?)"),
        (
            [],
            '[[expect]]\nvariable = "plant.thetab"\nmax_abs = 1\n',
            "'plant.thetab' is not recorded (did you mean 'plant.theta_b'?)",
        ),
    ],
)
def test_a_mistyped_variable_gets_the_closest_one(capsys, tmp_path, fmus, extra, toml, expected):
    scenario = tmp_path / "s.toml"
    scenario.write_text(f"[simulation]\nstop = 0.01\n{toml}")
    args = ["run", str(scenario), "-o", str(tmp_path / "out"), "--fmus", str(fmus["WipPlant"].parent), *extra]
    code, err = refused(capsys, *args)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and expected in lines[0], err


def test_a_quick_look_at_the_paper_passes_its_expectations_are_not_judged(fmus, tmp_path, capsys):
    """`run paper --stop 0.01`: the run completes; the expectations whose window starts later are
    'skip' (the run says nothing of them) and fail no run: exit 0. A run that fell before a window
    still fails it."""
    code = main(["run", "paper", "--stop", "0.01", "-o", str(tmp_path / "q"), "--fmus", str(fmus["WipPlant"].parent)])
    out = capsys.readouterr().out
    assert code == 0 and "pass: does not fall" in out, out
    assert out.count("skip: ") == 2 and "not judged: the run ended at 0.01 s, before its window" in out
    heavy = [
        "run",
        "paper",
        "--set",
        "plant.m_b=120",
        "--set",
        "controller.u_max=300",
        "--stop",
        "2",
        "-o",
        str(tmp_path / "h"),
    ]
    heavy.append("--fmus")
    code = main([*heavy, str(fmus["WipPlant"].parent)])
    out = capsys.readouterr().out
    assert code == 1 and "FAIL: does not fall" in out and "skip" not in out, out


def test_a_table_written_for_another_fmu_says_what_this_one_takes(fmus, tmp_path, capsys):
    """paper.toml's [controller] table sets the TSMC's c_smc; with the LQR in the controller's place
    the refusal names the LQR's parameters."""
    args = ["run", "paper", "--set", "system.controller=lqr", "--stop", "0.01", "-o", str(tmp_path / "l")]
    code, err = refused(capsys, *args, "--fmus", str(fmus["WipPlant"].parent))
    assert (
        code == 2 and "controller.c_smc: WipLqr ('controller') has no variable 'c_smc' (its [controller] table" in err
    )
    assert "is not for WipLqr, whose parameters are k1, k2, k3, k4, u_max" in err, err
