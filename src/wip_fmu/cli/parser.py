"""The ``wip-fmu`` command line: build the FMUs; run, list and plot scenarios; sweep them; export
them for other tools (SSP, container FMU).

Exit statuses (wip_fmu.cli.exits: one table maps each kind of error to one): 0 done (and every
expectation met), 1 the run did not complete or an expectation failed (results are written and say
why) or another tool's run failed, 2 a mistake in the input or a machine that lacks what the
command needs (a C compiler, a package): one line, nothing written; 74 the machine ran out of
something (the disk, a file-size limit, memory): one line naming the file, nothing partial kept;
124 --timeout ran out, 130 and 143 ended by SIGINT and SIGTERM.
"""

from __future__ import annotations

import argparse

from .. import registry
from ..distributions import installed_version
from . import commands


class _Version(argparse.Action):
    """--version: the text made only when asked (it reads three packages' metadata)."""

    def __init__(self, option_strings: list[str], dest: str, **kwargs: object) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, help=str(kwargs.get("help")))

    def __call__(self, parser: argparse.ArgumentParser, *_: object) -> None:
        print(version_text())  # on stdout, as argparse's own version action writes it
        parser.exit()


def version_text() -> str:
    """wip-fmu's version and those of the packages and the Python it runs on."""
    import platform

    from .. import __version__

    found = [
        f"{package} {installed_version(package) or '(not installed)'}"
        for package in ("pythonfmu", "pythonfmu3", "fmpy")
    ]
    return f"wip-fmu {__version__} ({', '.join(found)}, Python {platform.python_version()})"


def _fmi_option(command: argparse.ArgumentParser, text: str, default: int | None = None) -> None:
    from .. import FMI_VERSIONS as VERSIONS

    command.add_argument("--fmi", type=int, choices=VERSIONS, default=default, help=text)


def parser() -> argparse.ArgumentParser:
    """The command line: every command and option is declared in this module, a function a group."""
    text = (__doc__ or "").replace("``", "")  # the docstring's reST code marks are not for a terminal
    formatter = argparse.RawDescriptionHelpFormatter
    main = argparse.ArgumentParser(prog="wip-fmu", description=text, formatter_class=formatter)
    main.add_argument("--version", action=_Version, help="show the versions and exit")
    sub = main.add_subparsers(dest="command", required=True)
    for declare in (_build, _run, _exports, _trees, _sweep, _results):
        declare(sub)
    return main


Commands = argparse._SubParsersAction  # what add_subparsers returns


def _build(sub: Commands) -> None:
    build = sub.add_parser("build", help=f"build the FMUs: {', '.join(registry.names())}")
    build.add_argument(
        "-o",
        "--output",
        help="folder for the FMUs (default: the checkout's fmus/, or fmus/fmi3/ with --fmi 3; else a per-user cache)",
    )
    _fmi_option(build, "the FMI version of the FMUs: 2 (default) or 3", 2)
    build.add_argument(
        "--platform",
        action="append",
        metavar="NAME",
        help="a platform the FMUs must hold binaries for: x86_64-linux, x86_64-windows, aarch64-linux or all "
        "(repeatable; default: every platform that can be built here, the others named in one line)",
    )
    build.set_defaults(func=commands.cmd_build)


def _run(sub: Commands) -> None:
    run = sub.add_parser("run", help="run a scenario: results.csv, summary.json and, with --plot, the figures")
    run.add_argument("scenario", help="scenario file (TOML), e.g. scenarios/paper.toml")
    run.add_argument("-o", "--output", help="results folder (default: results/<scenario name>)")
    run.add_argument("--step", type=float, help="communication step [s] instead of the scenario's")
    run.add_argument("--stop", type=float, help="stop time [s] instead of the scenario's")
    run.add_argument(
        "--output-interval", type=float, help="time between recorded points [s] instead of the scenario's (>= step)"
    )
    run.add_argument("--plot", action="store_true", help="also write the paper's Figures 4-8 and an overview")
    run.add_argument("--show", action="store_true", help="--plot, then open the overview figure")
    run.add_argument("--animate", action="store_true", help="also write animation.gif: the unicycle as it ran")
    run.add_argument("--fmus", help="folder of the FMUs (default: fmus/, built when missing or out of date)")
    run.add_argument(
        "--realtime",
        action="store_true",
        help="pace the run to the wall clock (summary.json records how it kept time; Ctrl-C ends it with "
        "the results so far)",
    )
    run.add_argument("--speed", type=float, help="with --realtime: simulated seconds per wall-clock second (default 1)")
    run.add_argument(
        "--executor",
        choices=("compiled", "python"),
        default="compiled",
        help="who runs the steps: the compiled loop (default; the Python one where no C compiler is found) "
        "or the Python reference executor (the same results, slower)",
    )
    run.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="set a scenario key for this run, as a sweep names it (plant.m_b=90, controller.u_max=150, "
        "disturbance[1].gravity_fraction=0.2); the value is read as TOML; repeatable",
    )
    run.add_argument(
        "--checkpoint-every",
        type=float,
        metavar="DT",
        help="every DT simulated seconds, a checkpoint of the whole co-simulation into OUTPUT/checkpoints/",
    )
    run.add_argument(
        "--resume", metavar="FILE", help="go on from a checkpoint of this scenario (the results as if never stopped)"
    )
    _fmi_option(run, "run on the FMI 3.0 FMUs (3) or the FMI 2.0 ones (2) instead of [system] fmi")
    run.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    run.add_argument(
        "--timeout", type=float, help="end after this many seconds of wall time (exit 124), e.g. for an FMU that hangs"
    )
    run.set_defaults(func=commands.cmd_run)


def _exports(sub: Commands) -> None:
    for name, func, suffix, what in (
        (
            "export-ssp",
            commands.cmd_export_ssp,
            ".ssp",
            "an SSP 1.0 package of the scenario (SystemStructure.ssd, the FMUs)",
        ),
        ("export-container", commands.cmd_export_container, ".fmu", "one container FMU of the scenario's closed loop"),
    ):
        export = sub.add_parser(name, help=what)
        export.add_argument("scenario", help="scenario file (TOML)")
        export.add_argument("-o", "--output", required=True, help=f"the file to write (FILE{suffix})")
        export.add_argument("--step", type=float, help="communication step [s] instead of the scenario's")
        export.add_argument("--stop", type=float, help="stop time [s] instead of the scenario's")
        export.add_argument("--fmus", help="folder of the FMUs (default: fmus/, built when missing or out of date)")
        _fmi_option(export, "the FMI version of the FMUs to export (SSP 1.0 and fmucontainer hold FMI 2.0 FMUs)")
        export.set_defaults(func=func)


def _trees(sub: Commands) -> None:
    """The cross-check tree and the importers' matrix on it."""
    crosscheck = sub.add_parser(
        "crosscheck", help="the FMUs in the FMI Cross-Check's exporter layout, with input and reference files"
    )
    crosscheck.add_argument("-o", "--output", required=True, help="the folder of the tree (DIR/fmus/...)")
    crosscheck.add_argument(
        "--fmus",
        help="folder of the FMUs (default: built for x86_64 Linux alone, as a cross-check tree is one platform's)",
    )
    _fmi_option(crosscheck, "the FMI version of the FMUs: 2 (default) or 3", 2)
    crosscheck.set_defaults(func=commands.cmd_crosscheck)

    matrix = sub.add_parser("matrix", help="the cross-check tree run by each importing tool found here, as a matrix")
    matrix.add_argument("tree", help="the folder `wip-fmu crosscheck` wrote")
    matrix.add_argument("-o", "--output", help="the Markdown matrix to write (default: TREE/matrix.md)")
    matrix.add_argument("--compare", help="an earlier matrix: exit 1 when a cell that passed there fails now")
    matrix.add_argument("--fmus", help="folder of the FMI 2.0 FMUs for the closed loop (default: fmus/)")
    matrix.set_defaults(func=commands.cmd_matrix)


def _sweep(sub: Commands) -> None:
    sweep = sub.add_parser("sweep", help="many runs of a scenario with values varied (grid or Monte Carlo)")
    sweep.add_argument("sweep", help="sweep file (TOML), e.g. sweeps/sampling_rate.toml")
    sweep.add_argument("-o", "--output", help="results folder (default: results/sweep_<name>); reruns resume there")
    sweep.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    sweep.add_argument("--scheduler", help="a Dask scheduler address, tcp://host:port, instead of local workers")
    sweep.add_argument(
        "--timeout", type=float, help="local workers: a run taking longer [s] is stopped, a row with status timeout"
    )
    sweep.add_argument("--fmus", help="folder of the FMUs (default: fmus/, built when missing or out of date)")
    sweep.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    sweep.set_defaults(func=commands.cmd_sweep)


def _results(sub: Commands) -> None:
    """What reads the files: the list of scenarios and sweeps, the figures, the animation."""
    listing = sub.add_parser("list", help="the scenarios and the sweeps, one line each")
    listing.add_argument("folder", nargs="?", help="folder (default: the shipped scenarios and sweeps)")
    listing.set_defaults(func=commands.cmd_list)

    plotting = sub.add_parser("plot", help="the figures of a results.csv")
    plotting.add_argument("results", help="a results.csv written by `wip-fmu run`")
    plotting.add_argument("-o", "--output", help="folder for the figures (default: beside the table)")
    plotting.set_defaults(func=commands.cmd_plot)

    animating = sub.add_parser("animate", help="the unicycle drawn from a results.csv, as a GIF or an MP4")
    animating.add_argument("results", help="a results.csv written by `wip-fmu run`")
    animating.add_argument("-o", "--output", help="FILE.gif or FILE.mp4 (default: animation.gif beside the table)")
    animating.add_argument(
        "--speed", type=float, default=1.0, help="simulated seconds per second of animation (default 1: real time)"
    )
    animating.set_defaults(func=commands.cmd_animate)


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line's arguments; an option its command does not know is refused by that
    command's parser (its usage, not the top level's), with the closest option it has."""
    from ..suggest import did_you_mean

    top = parser()
    args, unknown = top.parse_known_args(argv)
    if unknown:
        commands = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction)).choices
        command = commands[args.command]
        options = [o for action in command._actions for o in action.option_strings]
        hint = did_you_mean(unknown[0].split("=", 1)[0], options)
        command.error(f"unrecognized arguments: {' '.join(unknown)}{hint}")
    return args
