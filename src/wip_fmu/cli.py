"""The ``wip-fmu`` command line: build the FMUs; run, list and plot scenarios; sweep them; export
them for other tools (SSP, container FMU).

Exit statuses (:class:`Exit`; :data:`ENDINGS` maps each kind of error to one): 0 done (and every
expectation met), 1 the run did not complete or an expectation failed (results are written and say
why) or another tool's run failed, 2 a mistake in the input (one line, nothing written), 3 the
machine lacks what the command needs (a C compiler, a package: one line), 124 ``--timeout`` ran
out, 130 and 143 ended by SIGINT and SIGTERM.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import time
from collections.abc import Iterator
from enum import IntEnum
from pathlib import Path

from .errors import InputError, SetupError, WipFmuError
from .locations import find, results_folder, shipped


class Exit(IntEnum):
    """How the command line ends."""

    DONE = 0
    FAILED = 1  # a run that did not complete or missed an expectation; another tool's run failed
    INPUT = 2  # a mistake in the input
    SETUP = 3  # the machine lacks what the command needs
    TIMED_OUT = 124  # as timeout(1)'s
    INTERRUPTED = 128 + signal.SIGINT  # as a shell reports a process a signal ended
    TERMINATED = 128 + signal.SIGTERM


#: each kind of error and how the command ends on it, with one line: the first row that matches
ENDINGS: tuple[tuple[type[BaseException], Exit], ...] = (
    (BrokenPipeError, Exit.DONE),  # the reader of our output went away (`| head`): nothing to report
    (InputError, Exit.INPUT),
    (OSError, Exit.INPUT),  # a file named on the command line that cannot be read or written
    (SetupError, Exit.SETUP),
    (WipFmuError, Exit.FAILED),
)


def ending(error: BaseException) -> Exit:
    """The exit status for ``error`` (:data:`ENDINGS`)."""
    return next(status for kind, status in ENDINGS if isinstance(error, kind))


class UsageError(InputError):
    """A user's mistake: one line, exit 2."""


#: the animation's file name in a results folder
ANIMATION = "animation.gif"


def cmd_build(args: argparse.Namespace) -> int:
    from .build import build_fmus
    from .locations import fmu_folder

    for path in build_fmus(Path(args.output) if args.output else fmu_folder(args.fmi), fmi=args.fmi):
        print(path)
    return Exit.DONE


def _fmu_dir(given: str | None, fmi: int = 2) -> Path:
    """The folder of the FMUs of FMI version ``fmi``; the default one (the checkout's fmus/ or
    fmus/fmi3/, else a per-user cache) is (re)built when missing or built from other code."""
    from .build import build_fmus, is_current
    from .locations import fmu_folder

    if given is not None:
        return Path(given)
    folder = fmu_folder(fmi)
    if not is_current(folder, fmi):
        print(f"building the FMI {fmi}.0 FMUs into {folder}/", file=sys.stderr)
        build_fmus(folder, fmi=fmi)
    return folder


def _loaded(args: argparse.Namespace, *settings: float | None):  # noqa: ANN202
    """The scenario of the command line, with its settings and FMI version (``--fmi``) applied."""
    from dataclasses import replace

    from . import scenario

    loaded = scenario.load(find(args.scenario, "scenarios")).with_settings(*settings)
    return replace(loaded, fmi=args.fmi) if args.fmi is not None else loaded


def cmd_run(args: argparse.Namespace) -> int:
    from . import analysis, results, scenario
    from .cosim.master import simulate

    loaded = _loaded(args, args.step, args.stop, args.output_interval)
    with signals_noted() as noted, deadline(args.timeout):
        setup = scenario.bind(loaded, _fmu_dir(args.fmus, loaded.fmi))
        if noted:
            raise Interrupted(noted[0], None)
        out = Path(args.output) if args.output else results_folder(loaded.name, loaded.path)
        results.check_folder(out)  # before the run, not after it

        started = time.perf_counter()
        with Progress(setup.settings, args.quiet, noted) as progress:
            result = simulate(setup.system, setup.settings, setup.sources, setup.events, progress)
        wall = time.perf_counter() - started
        if noted:  # after the last communication point the run looked at
            raise Interrupted(noted[0], result.stop_time)

    truth = analysis.truth_columns(result, setup)
    metrics = analysis.metrics(result, setup, truth)
    verdicts = analysis.verdicts(setup, result, truth)
    everything = result.table.joined(truth)
    table, summary_file = results.write(out, everything, results.summary(setup, result, metrics, verdicts, wall))

    steps = round((result.stop_time - setup.settings.start) / setup.settings.step)
    print(
        f"{loaded.name}: {result.status} at t = {result.stop_time:g} s, {steps} steps of {setup.settings.step:g} s "
        f"in {wall:.2f} s"
    )
    if result.message:
        print(f"  {result.message}")
    for verdict in verdicts:
        print(f"  {'pass' if verdict.passed else 'FAIL'}: {verdict.expectation} ({verdict.detail})")
    print(f"  wrote {table} and {summary_file}")
    if args.plot or args.show:
        from .plots import plot

        figures = plot(everything, out, loaded.name)
        for path in figures:
            print(f"  figure {path}")
        if args.show:
            _show(figures[0])
    if args.animate:
        from .animation import geometry, sample, write

        plant = setup.parameters("plant") if "plant" in setup.system.interfaces else None
        frames = sample(everything, str(table), fell=analysis.fell(result))
        drawn = write(frames, out / ANIMATION, *geometry(plant), loaded.name)
        print(f"  animation {drawn}")
    return Exit.DONE if all(v.passed for v in verdicts) and result.status != "error" else Exit.FAILED


def _show(figure: Path) -> None:
    """Open the overview in the desktop's viewer, where there is one."""
    import webbrowser

    if not webbrowser.open(figure.resolve().as_uri()):
        print(f"  (no viewer to show {figure}: open it yourself)")


class Interrupted(KeyboardInterrupt):
    """A run that a signal ended at a communication point: which signal, and when (None: before
    the run began)."""

    def __init__(self, signum: int, time: float | None) -> None:
        super().__init__(signum, time)
        self.signum, self.time = signum, time


@contextlib.contextmanager
def signals_noted() -> Iterator[list[int]]:
    """SIGINT and SIGTERM only noted while a run's FMUs execute Python in this process: raised
    there, the exception would end the FMU's call (an FMU error) instead of the run. The run looks
    at the list at its communication points (``Progress``)."""
    noted: list[int] = []
    handlers = {number: signal.signal(number, lambda n, _frame: noted.append(n)) for number in STOPPING}
    try:
        yield noted
    finally:
        for number, handler in handlers.items():
            signal.signal(number, handler)


#: the signals that end a run cleanly
STOPPING = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def deadline(seconds: float | None) -> Iterator[None]:
    """End the process after ``seconds`` [s] of wall time in the block, with one line and exit 124:
    an FMU that hangs in a call never hands control back, so the end cannot wait for it. The open
    FMUs' extracted folders are removed first; no results are written."""
    if seconds is None:
        yield
        return
    if not seconds > 0 or seconds == float("inf"):
        raise UsageError(f"--timeout {seconds:g}: must be a number of seconds > 0")
    import os
    import threading

    from .cosim.slave import remove_extracted

    def expire() -> None:
        print(f"wip-fmu run: timed out after {seconds:g} s (an FMU call may hang); nothing written", file=sys.stderr)
        remove_extracted()
        sys.stderr.flush()
        os._exit(Exit.TIMED_OUT)

    timer = threading.Timer(seconds, expire)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


class Progress:
    """A tqdm bar over simulated time, shown on a terminal only; it ends the run at a
    communication point when a stopping signal has been noted."""

    def __init__(self, settings, quiet: bool, noted: list[int] | None = None) -> None:  # noqa: ANN001
        self.settings, self.quiet, self.bar = settings, quiet, None
        self.noted = noted if noted is not None else []

    def __enter__(self):  # noqa: ANN204
        from tqdm import tqdm

        span = self.settings.stop - self.settings.start
        self.bar = tqdm(
            total=span,
            unit="s",
            disable=True if self.quiet else None,
            leave=False,
            bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s simulated [{elapsed}<{remaining}]",
        )
        return self.update

    def update(self, t: float) -> None:
        if self.noted:
            raise Interrupted(self.noted[0], t)
        self.bar.update(t - self.settings.start - self.bar.n)

    def __exit__(self, *_: object) -> None:
        self.bar.close()


def _bound(args: argparse.Namespace):  # noqa: ANN202
    from . import scenario
    from .export import check_version

    loaded = _loaded(args, args.step, args.stop)
    check_version(loaded)  # before FMUs of a version the exports cannot hold are built
    return scenario.bind(loaded, _fmu_dir(args.fmus, loaded.fmi))


def cmd_export_ssp(args: argparse.Namespace) -> int:
    from .export import export_ssp

    print(export_ssp(_bound(args), Path(args.output)))
    return Exit.DONE


def cmd_export_container(args: argparse.Namespace) -> int:
    from .export import export_container

    print(export_container(_bound(args), Path(args.output)))
    return Exit.DONE


def cmd_crosscheck(args: argparse.Namespace) -> int:
    from .build import FMUS
    from .crosscheck import write_tree

    folder = _fmu_dir(args.fmus, args.fmi)
    fmus = {spec.name: folder / f"{spec.name}.fmu" for spec in FMUS}
    for written in write_tree(Path(args.output), fmus, args.fmi):
        print(written)
    return Exit.DONE


def cmd_matrix(args: argparse.Namespace) -> int:
    from .matrix import git_commit, loop_errors, markdown, regressions, run_all

    root = Path(args.tree)
    if not (root / "fmus").is_dir():
        raise UsageError(f"{root}: no fmus/ folder: write the tree first (wip-fmu crosscheck -o {root})")
    text = markdown(run_all(root), loop_errors(_fmu_dir(args.fmus, 2)), git_commit())
    target = Path(args.output) if args.output else root / "matrix.md"
    failed = regressions(Path(args.compare).read_text(), text) if args.compare else []
    target.write_text(text)
    print(target)
    for cell in failed:
        print(f"wip-fmu matrix: passed in {args.compare}, failed now: {cell}", file=sys.stderr)
    return Exit.FAILED if failed else Exit.DONE


def cmd_sweep(args: argparse.Namespace) -> int:
    from . import sweep as sweeps
    from . import workers
    from .plots import sweep_figures

    loaded = sweeps.load(find(args.sweep, "sweeps"))
    fmu_dir = _fmu_dir(args.fmus or loaded.fmus, loaded.fmi)
    out = Path(args.output) if args.output else results_folder(f"sweep_{loaded.path.stem}", loaded.path)
    total = len(loaded.runs())
    from tqdm import tqdm

    bar = tqdm(total=total, unit="run", disable=True if args.quiet else None)

    def progress(done: int, _total: int) -> None:
        bar.update(done - bar.n)

    started = time.perf_counter()
    if args.scheduler and args.timeout is not None:
        raise UsageError("--timeout is for local workers: a Dask cluster's runs are not stopped by it")
    local = workers.local(args.workers, total, args.timeout)
    with workers.dask(args.scheduler) if args.scheduler else local as pool:
        table = sweeps.execute(loaded, out, fmu_dir, pool.submit, progress, pool.share)
    bar.close()
    rows = sweeps.read_rows(out)
    counts: dict[str, int] = {}
    for row in rows:
        key = "fell" if row["fell"] == "True" else row["status"]
        counts[key] = counts.get(key, 0) + 1
    summary = ", ".join(f"{n} {status}" for status, n in sorted(counts.items()))
    wall = time.perf_counter() - started
    print(f"{loaded.path.stem}: {len(rows)} of {total} runs in {out} ({summary}); {wall:.1f} s")
    print(f"  wrote {table}")
    varied = [p.key for p in loaded.parameters if len({r[p.key] for r in rows}) > 1] or [loaded.parameters[0].key]
    for path in sweep_figures(rows, varied, out, loaded.path.stem):
        print(f"  figure {path}")
    return Exit.DONE


def cmd_list(args: argparse.Namespace) -> int:
    from .scenario import read_description

    folder = Path(args.folder) if args.folder else shipped("scenarios")
    if not folder.is_dir():
        raise UsageError(f"{folder}: no such folder")
    files = sorted(folder.glob("*.toml"))
    if not files:
        raise UsageError(f"{folder}: no scenario files (*.toml)")
    width = max(len(f.stem) for f in files)
    for file in files:
        print(f"{file.stem:<{width}}  {read_description(file) or '(no description)'}")
    return Exit.DONE


def cmd_plot(args: argparse.Namespace) -> int:
    from .plots import plot
    from .results import load_summary, read_table

    table = Path(args.results)
    columns = read_table(table)
    summary = load_summary(table) or {}
    title = summary.get("scenario", {}).get("name", table.parent.name)
    for path in plot(columns, Path(args.output) if args.output else table.parent, title):
        print(path)
    return Exit.DONE


def cmd_animate(args: argparse.Namespace) -> int:
    from .animation import geometry, sample, write
    from .results import load_summary, read_table

    table = Path(args.results)
    summary = load_summary(table)
    fell = bool(((summary or {}).get("metrics") or {}).get("fell"))
    frames = sample(read_table(table), str(table), args.speed, fell=fell)
    title = (summary or {}).get("scenario", {}).get("name", table.parent.name)
    plant = ((summary or {}).get("fmus") or {}).get("plant", {}).get("parameters")
    output = Path(args.output) if args.output else table.parent / ANIMATION
    print(write(frames, output, *geometry(plant), title))
    return Exit.DONE


def version_text() -> str:
    """wip-fmu's version and those of the packages and the Python it runs on."""
    import platform
    from importlib import metadata

    from . import __version__

    found = []
    for package in ("pythonfmu", "pythonfmu3", "fmpy"):
        try:
            found.append(f"{package} {metadata.version(package)}")
        except metadata.PackageNotFoundError:
            found.append(f"{package} (not installed)")
    return f"wip-fmu {__version__} ({', '.join(found)}, Python {platform.python_version()})"


def _fmi_option(command: argparse.ArgumentParser, text: str, default: int | None = None) -> None:
    from .build import VERSIONS

    command.add_argument("--fmi", type=int, choices=VERSIONS, default=default, help=text)


def parser() -> argparse.ArgumentParser:
    main = argparse.ArgumentParser(
        prog="wip-fmu", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    main.add_argument("--version", action="version", version=version_text())
    sub = main.add_subparsers(dest="command", required=True)

    build = sub.add_parser("build", help="build the FMUs: WipPlant, WipObserver, WipController and WipLqr")
    build.add_argument(
        "-o",
        "--output",
        help="folder for the FMUs (default: the checkout's fmus/, or fmus/fmi3/ with --fmi 3; else a per-user cache)",
    )
    _fmi_option(build, "the FMI version of the FMUs: 2 (default) or 3", 2)
    build.set_defaults(func=cmd_build)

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
    _fmi_option(run, "run on the FMI 3.0 FMUs (3) or the FMI 2.0 ones (2) instead of [system] fmi")
    run.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    run.add_argument(
        "--timeout", type=float, help="end after this many seconds of wall time (exit 124), e.g. for an FMU that hangs"
    )
    run.set_defaults(func=cmd_run)

    for name, func, suffix, what in (
        ("export-ssp", cmd_export_ssp, ".ssp", "an SSP 1.0 package of the scenario (SystemStructure.ssd, the FMUs)"),
        ("export-container", cmd_export_container, ".fmu", "one container FMU of the scenario's closed loop"),
    ):
        export = sub.add_parser(name, help=what)
        export.add_argument("scenario", help="scenario file (TOML)")
        export.add_argument("-o", "--output", required=True, help=f"the file to write (FILE{suffix})")
        export.add_argument("--step", type=float, help="communication step [s] instead of the scenario's")
        export.add_argument("--stop", type=float, help="stop time [s] instead of the scenario's")
        export.add_argument("--fmus", help="folder of the FMUs (default: fmus/, built when missing or out of date)")
        _fmi_option(export, "the FMI version of the FMUs to export (SSP 1.0 and fmucontainer hold FMI 2.0 FMUs)")
        export.set_defaults(func=func)

    crosscheck = sub.add_parser(
        "crosscheck", help="the FMUs in the FMI Cross-Check's exporter layout, with input and reference files"
    )
    crosscheck.add_argument("-o", "--output", required=True, help="the folder of the tree (DIR/fmus/...)")
    crosscheck.add_argument("--fmus", help="folder of the FMUs (default: fmus/, built when missing or out of date)")
    _fmi_option(crosscheck, "the FMI version of the FMUs: 2 (default) or 3", 2)
    crosscheck.set_defaults(func=cmd_crosscheck)

    matrix = sub.add_parser("matrix", help="the cross-check tree run by each importing tool found here, as a matrix")
    matrix.add_argument("tree", help="the folder `wip-fmu crosscheck` wrote")
    matrix.add_argument("-o", "--output", help="the Markdown matrix to write (default: TREE/matrix.md)")
    matrix.add_argument("--compare", help="an earlier matrix: exit 1 when a cell that passed there fails now")
    matrix.add_argument("--fmus", help="folder of the FMI 2.0 FMUs for the closed loop (default: fmus/)")
    matrix.set_defaults(func=cmd_matrix)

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
    sweep.set_defaults(func=cmd_sweep)

    listing = sub.add_parser("list", help="the scenarios, one line each")
    listing.add_argument("folder", nargs="?", help="folder (default: the shipped scenarios)")
    listing.set_defaults(func=cmd_list)

    plotting = sub.add_parser("plot", help="the figures of a results.csv")
    plotting.add_argument("results", help="a results.csv written by `wip-fmu run`")
    plotting.add_argument("-o", "--output", help="folder for the figures (default: beside the table)")
    plotting.set_defaults(func=cmd_plot)

    animating = sub.add_parser("animate", help="the unicycle drawn from a results.csv, as a GIF or an MP4")
    animating.add_argument("results", help="a results.csv written by `wip-fmu run`")
    animating.add_argument("-o", "--output", help="FILE.gif or FILE.mp4 (default: animation.gif beside the table)")
    animating.add_argument(
        "--speed", type=float, default=1.0, help="simulated seconds per second of animation (default 1: real time)"
    )
    animating.set_defaults(func=cmd_animate)
    return main


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the process is, so that it ends as on Ctrl-C: the FMUs freed and their
    extracted copies removed, workers stopped, no results pair written."""


def _terminate(_signal: int, _frame: object) -> None:
    raise Terminated


def main(argv: list[str] | None = None) -> int:
    from .cosim.recording import give_back_large_buffers

    args = parser().parse_args(argv)
    give_back_large_buffers()  # a long run's memory stays bounded
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:  # a caller's own handler is kept
        signal.signal(signal.SIGTERM, _terminate)
    try:
        return args.func(args)
    except (WipFmuError, OSError) as error:
        status = ending(error)
        if status != Exit.DONE:
            text = f"{error.filename or ''}: {error.strerror or error}" if isinstance(error, OSError) else error
            print(f"wip-fmu {args.command}: {text}", file=sys.stderr)
        return status
    except Interrupted as interrupt:
        when = "before the run began" if interrupt.time is None else f"at t = {interrupt.time:g} s"
        name = signal.Signals(interrupt.signum).name
        print(f"wip-fmu {args.command}: interrupted {when} ({name}); nothing written", file=sys.stderr)
        return Exit.TERMINATED if interrupt.signum == signal.SIGTERM else Exit.INTERRUPTED
    except KeyboardInterrupt as interrupt:
        terminated = isinstance(interrupt, Terminated)
        print(f"wip-fmu {args.command}: {'terminated (SIGTERM)' if terminated else 'interrupted'}", file=sys.stderr)
        return Exit.TERMINATED if terminated else Exit.INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
