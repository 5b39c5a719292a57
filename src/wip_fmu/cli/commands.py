"""The commands of the command line, one function each: build, run, export, sweep, list, plot, ..."""

from __future__ import annotations

import argparse
import contextlib
import math
import signal
import sys
import time
from pathlib import Path

from ..locations import find, results_folder, shipped
from .exits import Exit, UsageError
from .stopping import Interrupted, Progress, deadline, signals_noted

#: the animation's file name in a results folder
ANIMATION = "animation.gif"


def cmd_build(args: argparse.Namespace) -> int:
    from ..build import build_fmus
    from ..locations import fmu_folder

    dest = Path(args.output) if args.output else fmu_folder(args.fmi)
    for path in build_fmus(
        dest, fmi=args.fmi, platforms=args.platform, report=lambda text: print(text, file=sys.stderr)
    ):
        print(path)
    return Exit.DONE


def _fmu_dir(given: str | None, fmi: int = 2) -> Path:
    """The folder of the FMUs of FMI version ``fmi``; the default one (the checkout's fmus/ or
    fmus/fmi3/, else a per-user cache) is (re)built when missing or built from other code."""
    from ..build import current_fmus

    if given is not None:
        return Path(given)
    return current_fmus(fmi, lambda text: print(text, file=sys.stderr))


def _loaded(args: argparse.Namespace, *settings: float | None):  # noqa: ANN202
    """The scenario of the command line, with its settings and FMI version (``--fmi``) applied."""
    from dataclasses import replace

    from .. import scenario

    path = find(args.scenario, "scenarios")
    assignments = getattr(args, "set", None) or []
    if assignments:
        from ..scenario.keys import UnsettableKeyError, load_document, parse_assignment

        try:
            values = dict(parse_assignment(text) for text in assignments)
        except UnsettableKeyError as error:
            raise scenario.ScenarioError(f"{path}: --set {error}") from None
        loaded = load_document(path, values)
    else:
        loaded = scenario.load(path)
    loaded = loaded.with_settings(*settings)
    return replace(loaded, fmi=args.fmi) if args.fmi is not None else loaded


def cmd_run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from .. import scenario
    from ..results import analysis, store
    from ..runs import execute

    speed = _speed(args)
    loaded = _loaded(args, args.step, args.stop, args.output_interval)
    loaded = replace(loaded, settings=replace(loaded.settings, executor=args.executor))
    if speed is not None:
        _check_pacing(speed, loaded.settings.stop - loaded.settings.start)
    with signals_noted() as noted, deadline(args.timeout):
        # the instances the check opens stay for the run (freed on leaving if it never takes them)
        with scenario.bind(loaded, _fmu_dir(args.fmus, loaded.fmi), keep=True) as setup:
            if noted:
                raise Interrupted(noted[0], None)
            out = Path(args.output) if args.output else results_folder(loaded.name, loaded.path)
            store.check_folder(out)  # before the run, not after it
            checkpoints, resume = _checkpointing(args, setup, out)

            pacer = _pacer(speed, noted) if speed is not None else None
            # a real-time run stops at the point a signal is noted, its results kept (the pacer's
            # stop): the progress bar does not end it there
            with Progress(setup.settings, args.quiet, None if pacer else noted) as progress:
                run = execute(setup, progress, pacer, checkpoints, resume)
            if noted and pacer is None:  # after the last communication point the run looked at
                raise Interrupted(noted[0], run.result.stop_time)

    result, verdicts, wall, everything = run.result, run.verdicts, run.wall_time, run.table
    if resume is not None and not result.complete and store.holds_complete(out):
        # a run that failed from a resumed state never takes the place of a complete pair
        print(
            f"wip-fmu run: the run resumed from {args.resume} ended {result.status} at t = {result.stop_time:g} s "
            f"({result.message}); the complete results in {out}/ are kept",
            file=sys.stderr,
        )
        return Exit.FAILED
    table, summary_file = run.write(out)

    steps = round((result.stop_time - setup.settings.start) / setup.settings.step)
    print(
        f"{loaded.name}: {result.status} at t = {result.stop_time:g} s, {steps} steps of {setup.settings.step:g} s "
        f"in {wall:.2f} s"
    )
    if result.message:
        print(f"  {result.message}")
    for verdict in verdicts:
        mark = "pass" if verdict.passed and verdict.judged else "skip" if verdict.passed else "FAIL"
        print(f"  {mark}: {verdict.expectation} ({verdict.detail})")
    print(f"  wrote {table} and {summary_file}")
    if args.plot or args.show:
        from ..results.plots import plot

        figures = plot(everything, out, loaded.name, run.marks)
        for path in figures:
            print(f"  figure {path}")
        if args.show:
            _show(figures[0])
    if result.status == "interrupted":
        return Exit.TERMINATED if noted and noted[0] == signal.SIGTERM else Exit.INTERRUPTED
    if args.animate:
        from ..results.animation import geometry, sample, write

        body = setup.template.measures.body
        plant = setup.parameters(body) if body in setup.system.interfaces else None
        frames = sample(everything, str(table), fell=analysis.fell(result, setup), ground=setup.template.ground_contact)
        with _frames_bar(len(frames)) as bar:
            drawn = write(frames, out / ANIMATION, *geometry(plant), loaded.name, progress=bar)
        print(f"  animation {drawn}")
    return Exit.DONE if run.passed else Exit.FAILED


def _speed(args: argparse.Namespace) -> float | None:
    """The pacing of ``--realtime`` [simulated s per wall s], None without it; a bad --speed is a UsageError."""
    if args.speed is not None and not args.realtime:
        raise UsageError("--speed: paces a run to the wall clock: give --realtime too")
    if not args.realtime:
        return None
    speed = 1.0 if args.speed is None else args.speed
    if not (math.isfinite(speed) and speed > 0):
        raise UsageError(f"--speed: must be a finite number > 0 (simulated seconds per second), got {speed:g}")
    return speed


def _check_pacing(speed: float, span: float) -> None:
    """A run of ``span`` simulated seconds at ``speed`` must last a wall time the clock holds (a
    speed of 1e-300 makes it infinite: Python's sleep overflows)."""
    from ..cosim.pacing import MAX_WALL

    wall = span / speed
    if not wall <= MAX_WALL:
        raise UsageError(
            f"--speed: {speed:g} makes the run's {span:g} s last {wall:.3g} s of wall time; the clock paces at most "
            f"{MAX_WALL:.0e} s (give a speed of at least {span / MAX_WALL:.3g})"
        )


def _checkpointing(args: argparse.Namespace, setup, out: Path):  # noqa: ANN001, ANN202
    """(checkpoints every --checkpoint-every into ``out``/checkpoints/, or None; the snapshot of
    --resume, or None): a bad interval is a UsageError, a checkpoint of another run a CheckpointError."""
    from ..cosim.snapshot import Checkpoints
    from ..results import checkpoints

    belongs = checkpoints.identity(setup) if args.checkpoint_every is not None or args.resume else {}
    writer = None
    if args.checkpoint_every is not None:
        every, step = args.checkpoint_every, setup.settings.step
        if not (math.isfinite(every) and every >= step):
            raise UsageError(f"--checkpoint-every: must be at least the step ({step:g} s), got {every:g}")
        writer = Checkpoints(int(every / step + 1e-9), checkpoints.Writer(out / checkpoints.FOLDER, belongs))
    return writer, checkpoints.read(Path(args.resume), belongs) if args.resume else None


def _pacer(speed: float, noted: list[int]):  # noqa: ANN202 - a cosim.pacing.Pacer
    """The pacer of a real-time run: it says once when the run cannot keep up, and stops the run at
    the communication point after a signal was noted."""
    from ..cosim.pacing import Pacer

    def behind(t: float, lateness: float) -> None:
        print(
            f"wip-fmu run: cannot keep up with the wall clock at speed {speed:g}: t = {t:g} s came "
            f"{lateness * 1e3:.0f} ms late (summary.json's pacing says how late the points came)",
            file=sys.stderr,
        )

    return Pacer(speed, behind, lambda: f"stopped by {signal.Signals(noted[0]).name}" if noted else None)


def _show(figure: Path) -> None:
    """Open the overview in the desktop's viewer, where there is one."""
    import webbrowser

    if not webbrowser.open(figure.resolve().as_uri()):
        print(f"  (no viewer to show {figure}: open it yourself)")


def _bound(args: argparse.Namespace):  # noqa: ANN202
    from .. import scenario
    from ..interop.export import check_version

    loaded = _loaded(args, args.step, args.stop)
    check_version(loaded)  # before FMUs of a version the exports cannot hold are built
    return scenario.bind(loaded, _fmu_dir(args.fmus, loaded.fmi))


def cmd_export_ssp(args: argparse.Namespace) -> int:
    from ..interop.export import export_ssp

    print(export_ssp(_bound(args), Path(args.output)))
    return Exit.DONE


def cmd_export_container(args: argparse.Namespace) -> int:
    from ..interop.export import export_container

    print(export_container(_bound(args), Path(args.output)))
    return Exit.DONE


def cmd_crosscheck(args: argparse.Namespace) -> int:
    import tempfile

    from ..build import build_fmus
    from ..interop.crosscheck import PLATFORM, write_tree
    from ..registry import FMUS

    with tempfile.TemporaryDirectory(prefix="wipfmu_crosscheck_") as tmp:
        # a cross-check tree is one platform's, and its FMUs at most 10 MB: by default they are
        # built for that platform alone (the build's FMUs carry every platform's interpreter)
        folder = Path(args.fmus) if args.fmus else Path(tmp)
        if not args.fmus:
            build_fmus(folder, fmi=args.fmi, platforms=[PLATFORM])
        fmus = {spec.name: folder / spec.file for spec in FMUS}
        for written in write_tree(Path(args.output), fmus, args.fmi):
            print(written)
    return Exit.DONE


def cmd_matrix(args: argparse.Namespace) -> int:
    from ..interop.matrix import git_commit, loop_errors, markdown, regressions, run_all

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
    from ..results.sweep_plots import sweep_figures
    from ..study import sweep as sweeps
    from ..study import sweep_file, workers

    loaded = sweep_file.load(find(args.sweep, "sweeps"))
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
        guard = (lambda: deadline(args.timeout, "sweep")) if args.timeout is not None else contextlib.nullcontext
        table = sweeps.execute(loaded, out, fmu_dir, pool.submit, progress, pool.share, guard, pool.gone)
    bar.close()
    rows = sweeps.read_rows(out)
    counts: dict[str, int] = {}
    for row in rows:
        key = "fell" if row["fell"] == "True" else row["status"]
        counts[key] = counts.get(key, 0) + 1
    summary = ", ".join(f"{n} {status}" for status, n in sorted(counts.items()))
    varied = [p.key for p in loaded.parameters if len({r[p.key] for r in rows}) > 1] or [loaded.parameters[0].key]
    drawing = time.perf_counter()
    figures = sweep_figures(rows, varied, out, loaded.path.stem)
    ended = time.perf_counter()
    # the time printed is the whole command's: the figures of a large sweep take seconds too
    print(
        f"{loaded.path.stem}: {len(rows)} of {total} runs in {out} ({summary}); {ended - started:.1f} s"
        f" (the figures {ended - drawing:.1f} s)"
    )
    print(f"  wrote {table}")
    for path in figures:
        print(f"  figure {path}")
    return Exit.DONE


def cmd_list(args: argparse.Namespace) -> int:
    """The scenarios (``wip-fmu run NAME``), then the sweeps (``wip-fmu sweep NAME``, marked
    ``sweep``) of a folder, or the shipped ones: one line each, with its description."""
    from ..scenario import read_heading

    if args.folder:
        files = sorted(Path(args.folder).glob("*.toml")) if Path(args.folder).is_dir() else None
        if files is None:
            raise UsageError(f"{args.folder}: no such folder")
        if not files:
            raise UsageError(f"{args.folder}: no scenario files (*.toml)")
        headings = {f: read_heading(f) for f in files}
    else:  # a shipped sweep's base scenario (a scenario among the sweeps) is not offered as a sweep
        headings = {f: read_heading(f) for f in sorted(shipped("scenarios").glob("*.toml"))}
        headings |= {f: h for f in sorted(shipped("sweeps").glob("*.toml")) if (h := read_heading(f))[1]}
    width = max(len(f.stem) + (6 if sweep else 0) for f, (_, sweep) in headings.items())
    for file, (description, sweep) in sorted(headings.items(), key=lambda item: (item[1][1], item[0].stem)):
        label = f"sweep {file.stem}" if sweep else file.stem
        print(f"{label:<{width}}  {description or '(no description)'}")
    return Exit.DONE


def cmd_plot(args: argparse.Namespace) -> int:
    from ..results.plots import plot
    from ..results.store import ResultsError, as_components, read_table, summary_beside

    table = Path(args.results)
    columns = as_components(read_table(table))
    beside = summary_beside(table)
    title = beside.name or table.parent.name
    try:
        figures = plot(columns, Path(args.output) if args.output else table.parent, title, beside.marks)
    except ResultsError as error:
        raise ResultsError(f"{table}: {error}") from None
    for path in figures:
        print(path)
    return Exit.DONE


def cmd_animate(args: argparse.Namespace) -> int:
    from ..results.animation import geometry, sample, write
    from ..results.store import as_components, read_table, summary_beside

    table = Path(args.results)
    beside = summary_beside(table)
    frames = sample(as_components(read_table(table)), str(table), args.speed, fell=beside.fell, ground=beside.ground)
    output = Path(args.output) if args.output else table.parent / ANIMATION
    with _frames_bar(len(frames)) as bar:
        print(write(frames, output, *geometry(beside.plant), beside.name or table.parent.name, progress=bar))
    return Exit.DONE


@contextlib.contextmanager
def _frames_bar(total: int):  # noqa: ANN202 - yields an update function
    """A progress bar over an animation's frames, on a terminal only (drawing takes seconds)."""
    if not sys.stderr.isatty():
        yield None
        return
    from tqdm import tqdm

    with tqdm(total=total, unit="frame", leave=False) as bar:
        yield bar.update
