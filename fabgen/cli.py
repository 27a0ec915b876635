"""Command line: ``fabgen make``, ``check``, ``fix`` and ``view`` of a CONFIG."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from fabgen import __version__
from fabgen.huge_pages import prefer_small_pages

__all__ = ["entry", "main"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
#: 128 + the signal number, as a shell reports a process ended by it.
EXIT_INTERRUPTED, EXIT_TERMINATED = 128 + signal.SIGINT, 128 + signal.SIGTERM
PATTERN_TYPES = ("strip", "zigzag", "tessellation", "cylinder", "cellular")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="fabgen",
        description="One-DOF rigid-foldable structures from space curves, and their files.",
    )
    p.add_argument("--version", action="version", version=f"fabgen {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    make = sub.add_parser("make", help="build a config and write its files")
    make.add_argument("config", type=Path, help="the YAML config")
    make.add_argument("-o", "--output", type=Path, help="output folder (default: output.dir)")
    make.add_argument(
        "--formats",
        help="comma-separated files to write, instead of output.formats (e.g. fold,svg,json)",
    )
    make.add_argument(
        "--strict",
        action="store_true",
        help="exit 1 if a check fails or the thick panels collide in the designed state",
    )
    make.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    make.add_argument(
        "--threads",
        type=_threads,
        help="threads for the interference sweep (default: the usable cores, at most 4)",
    )
    make.add_argument("--debug", action="store_true", help="show tracebacks")
    check = sub.add_parser(
        "check",
        help="run every refusal make would (no solids, no sweep) and print the plan; write nothing",
    )
    check.add_argument("config", type=Path)
    check.add_argument("-o", "--output", type=Path, help="output folder make would write to")
    check.add_argument("--formats", help="comma-separated files make would write, as for make")
    check.add_argument(
        "-q", "--quiet", action="store_true", help="on a refusal, write no problem picture"
    )
    check.add_argument("--debug", action="store_true", help="show tracebacks")
    fix = sub.add_parser("fix", help="write the nearest config that builds, for a refused one")
    fix.add_argument("config", type=Path)
    fix.add_argument(
        "-o", "--output", type=Path, help="the fixed config (default: <stem>_fixed.yaml beside it)"
    )
    fix.add_argument("--debug", action="store_true", help="show tracebacks")
    new = sub.add_parser("new", help="write a commented starter config")
    new.add_argument("type", choices=PATTERN_TYPES, help="the pattern type")
    new.add_argument("path", type=Path, nargs="?", help="default: <type>.yaml here")
    sub.add_parser("schema", help="print the JSON Schema of the config")
    view = sub.add_parser(
        "view", help="build (with html), serve report.html on 127.0.0.1, rebuild on every save"
    )
    view.add_argument("config", type=Path, help="the YAML config")
    view.add_argument("-o", "--output", type=Path, help="output folder (default: output.dir)")
    view.add_argument("--port", type=_port, default=0, help="port (default: a free one)")
    view.add_argument(
        "--formats", help="comma-separated files to write, instead of output.formats; html added"
    )
    make.add_argument("--open", action="store_true", help="open report.html when done")
    sweep = sub.add_parser("sweep", help="evaluate the designs of a sweep file on Dask")
    sweep.add_argument("sweep", type=Path, help="the YAML sweep file")
    sweep.add_argument("-o", "--output", type=Path, help="sweep folder (default: its output)")
    sweep.add_argument(
        "--scheduler", help="tcp://HOST:PORT of a running Dask scheduler (default: a local one)"
    )
    sweep.add_argument("--workers", type=int, help="local worker processes (default: one per CPU)")
    sweep.add_argument("--retry-failed", action="store_true", help="run failed designs again")
    sweep.add_argument("-q", "--quiet", action="store_true", help="no progress, only the summary")
    return p


def _threads(text: str) -> int:
    """A thread count for ``--threads`` (1 or more)."""
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a thread count (a whole number, 1 or more; leave --threads out "
            "for the usable cores, at most 4)"
        )
    return int(text)


def _port(text: str) -> int:
    """A TCP port number for ``--port`` (0: any free port)."""
    if not text.isdigit() or int(text) > 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port (0 to 65535; 0: a free one)")
    return int(text)


class _Progress:
    """Stage names as the build goes: one updating line on a terminal, plain lines otherwise."""

    def __init__(self, stream) -> None:
        self.stream = stream
        self.tty = stream.isatty()
        self.start = time.perf_counter()

    def __call__(self, stage: str) -> None:
        elapsed = time.perf_counter() - self.start
        if self.tty:
            self.stream.write(f"\r\033[K  [{elapsed:5.1f} s] {stage} ...")
            self.stream.flush()
        else:
            print(f"  [{elapsed:5.1f} s] {stage} ...", file=self.stream)

    def done(self) -> None:
        if self.tty:
            self.stream.write("\r\033[K")
            self.stream.flush()


def _refusal(loaded, err, folder: Path | None) -> str:
    """``file:line: key: message`` for a design the geometry refuses, the lines saying where
    on the curve, and (into ``folder``, unless None) the problem picture."""
    from fabgen.refusal import problem_name, refusal_of

    refusal = refusal_of(loaded, err, picture=folder is not None)
    lines = [refusal.text, *refusal.details]
    if folder is not None and refusal.svg is not None:
        target = folder / problem_name(loaded)
        try:
            _write_whole(target, refusal.svg)
            lines.append(f"  picture of the problem: {target}")
        except OSError as failed:
            lines.append(f"  (no picture of the problem: {failed.strerror or failed})")
    return "\n".join(lines)


def _write_whole(target: Path, text: str) -> None:
    """Write ``text`` to ``target`` (its folder made if need be), so that no half file is
    ever seen there and nothing else in the folder is touched."""
    from fabgen.atomic import write_atomic

    target.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(target, text)


def _drop_stale_problem(loaded, folder: Path) -> None:
    """A successful build leaves no problem picture of an earlier refusal behind."""
    from fabgen.refusal import problem_name

    (folder / problem_name(loaded)).unlink(missing_ok=True)


def _dof_text(report: dict) -> str:
    if report["dof"] is None:
        return "undetermined"
    where = report.get("dof_fold_angle_deg", report["fold_angle_deg"])
    at = "" if abs(where - report["fold_angle_deg"]) < 1e-9 else f" (at the {where:.4g} deg frame)"
    return f"{report['dof']}{at}"


def _summary(result) -> str:
    r = result.report
    lines = [f"fabgen: {r['name']} ({r['pattern']}) -> {result.output_dir}"]
    lines += [f"  wrote {p.name}" for p in result.files]
    lines.append(
        f"  {r['panels']} panels, {r['vertices']} vertices, DOF {_dof_text(r)}, "
        f"designed at {r['fold_angle_deg']:.4g} deg, motion "
        f"{r['motion_range_deg'][0]:g}..{r['motion_range_deg'][1]:g} deg"
    )
    lines.append(
        f"  Kawasaki {r['max_kawasaki_error_deg']:.1e} deg, isometry "
        f"{r['max_isometry_error']:.1e}, planarity {r['max_planarity_error_mm']:.1e} mm, "
        f"closure {r['max_closure_error_mm']:.1e} mm"
    )
    lines += _fabrication_lines(r)
    lines += [f"  warning: {w}" for w in r["warnings"]] or ["  no warnings"]
    return "\n".join(lines)


def _fabrication_lines(r: dict) -> list[str]:
    """The verdict on the thick panels: buildable with its range, or what is wrong."""
    if r.get("buildable") is None:
        return []
    if not r["buildable"]:
        return [f"  NOT BUILDABLE: {p}" for p in r["fabrication_problems"]]
    lo, hi = r["collision_free_range_deg"]
    return [
        f"  buildable: thick panels collision-free from {lo:.4g} to {hi:.4g} deg "
        f"(designed {r['fold_angle_deg']:.4g}), trimmed to fold {r['fold_cap_deg']:.4g} deg "
        "at most"
    ]


def _strict_failures(r: dict) -> list[str]:
    """Why ``--strict`` exits 1: failed checks (an undetermined DOF among them), an
    unbuildable design (its thick panels collide in the designed state)."""
    reasons = []
    if not r["checks_passed"]:
        reasons.append("a check exceeds its tolerance (see the warnings)")
    if r.get("buildable") is False:
        reasons += r["fabrication_problems"]
    return reasons


def _plan_text(plan, files: list[str], target: Path) -> str:
    """What ``fabgen check`` prints: the design, its sheets and the files ``make`` writes."""
    c = plan.loaded.config
    cp = plan.cp
    lines = [
        f"fabgen check: {plan.loaded.path} is valid",
        f"  name {plan.loaded.name}, curve {c.curve.type} with {len(plan.points) - 1} segments",
        f"  pattern {c.pattern.type}: "
        + ", ".join(f"{k} {v}" for k, v in c.pattern.model_dump().items() if k != "type"),
        f"  {cp.n_faces} panels in {cp.n_sheets} sheet(s), {cp.n_vertices} vertices, "
        f"{c.motion.steps} motion states",
    ]
    made = plan.fabrication
    if made is not None:
        import math

        sheets = "" if made.layout is None else f", {made.layout.n_sheets} laser sheet(s)"
        lines.append(
            f"  {c.fabrication.thickness:g} mm panels ({c.fabrication.hinge}), trimmed to fold "
            f"{math.degrees(made.cap):.4g} deg at most{sheets}"
        )
        lines += [f"  NOT BUILDABLE: {p}" for p in made.problems]
    lines.append(f"  would write to {target}: {', '.join(files)}")
    return "\n".join(lines + [f"  warning: {w}" for w in plan.warnings])


def _open_report(path: Path) -> None:
    import webbrowser

    if path.exists():
        webbrowser.open(path.resolve().as_uri())
    else:
        print(f"fabgen: no {path.name} in this build (add html to the formats)", file=sys.stderr)


def _formats(text: str) -> list[str] | bool:
    """The ``--formats`` list, or False (after saying why) if it names an unknown format."""
    from fabgen.config.models import FORMATS

    wanted = [f.strip() for f in text.split(",") if f.strip()]
    unknown = [f for f in wanted if f not in FORMATS]
    if unknown or not wanted:
        print(
            f"fabgen: --formats: unknown {', '.join(unknown) or 'empty list'}; "
            f"allowed: {', '.join(FORMATS)}",
            file=sys.stderr,
        )
        return False
    return wanted


def _new(kind: str, path: Path | None) -> int:
    """Write the starter config of a pattern type; never overwrite a file."""
    from importlib.resources import files

    target = path or Path(f"{kind}.yaml")
    if target.exists():
        print(f"fabgen new: {target} exists; give another path", file=sys.stderr)
        return EXIT_BAD_INPUT
    schema = Path(str(files("fabgen") / "schema.json")).resolve().as_uri()
    text = (files("fabgen") / "templates" / f"{kind}.yaml").read_text(encoding="utf-8")
    text = text.replace("{schema}", schema).replace("{path}", str(target))
    text = text.replace("{name}", target.stem)
    target.write_text(text, encoding="utf-8")
    print(f"fabgen new: wrote {target}; build it with: fabgen make {target}")
    return EXIT_OK


def schema_text() -> str:
    """The JSON Schema of a config file, as ``fabgen schema`` prints it."""
    import json

    from fabgen.config import Config

    return json.dumps(Config.model_json_schema(), indent=2, sort_keys=True) + "\n"


_KEPT = "the output folder holds the earlier results or the complete new ones, never a mix"


class _Terminated(BaseException):
    """SIGTERM, raised like KeyboardInterrupt so that the staging folder is cleaned up."""


#: Signals received while the command runs. numpy turns an exception raised inside some of
#: its operations (comparing structured arrays) into a TypeError, so the error that reaches
#: the command may not say that it was interrupted; this does.
_RECEIVED: set[int] = set()


@contextmanager
def _sigterm_raises() -> Iterator[None]:
    """Turn SIGTERM into :class:`_Terminated`, and note it and SIGINT, while the command
    runs (main thread only)."""

    def raise_terminated(signum, frame):
        _RECEIVED.add(signal.SIGTERM)
        raise _Terminated

    def raise_interrupt(signum, frame):
        _RECEIVED.add(signal.SIGINT)
        raise KeyboardInterrupt

    _RECEIVED.clear()
    try:
        previous = signal.signal(signal.SIGTERM, raise_terminated)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    previous_int = signal.getsignal(signal.SIGINT)
    if previous_int is signal.default_int_handler:
        signal.signal(signal.SIGINT, raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
        if previous_int is signal.default_int_handler:
            signal.signal(signal.SIGINT, previous_int)


def _reraise_signal(err: Exception) -> None:
    """Raise the signal that ``err`` stands for, if one was received (see ``_RECEIVED``)."""
    if signal.SIGTERM in _RECEIVED:
        raise _Terminated from err
    if signal.SIGINT in _RECEIVED:
        raise KeyboardInterrupt from err


def _write_failure(err: OSError, target: Path) -> str:
    """One line for a failed write, naming the output folder (a full disk has no file name)."""
    reason = err.strerror or str(err)
    if err.filename:
        reason += f" ({err.filename})"
    return (
        f"fabgen: cannot write the output to {target}: {reason}; earlier results are as they were"
    )


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (2 for bad input, 130 interrupted)."""
    prefer_small_pages()  # before numpy is imported; the sweep's workers inherit it
    try:
        with _sigterm_raises():
            return _run(_parser().parse_args(argv))
    except KeyboardInterrupt:  # also during the imports, which take most of a second
        print(f"fabgen: interrupted; {_KEPT}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except _Terminated:
        print(f"fabgen: terminated; {_KEPT}", file=sys.stderr)
        return EXIT_TERMINATED


def _fix(loaded, args: argparse.Namespace) -> int:
    """``fabgen fix``: the nearest config that builds, written beside the config."""
    from fabgen.refusal import refusal_of
    from fabgen.repair import NoRepair, default_output, refuse_target, repair, write_fixed

    target = args.output or default_output(args.config)
    if why := refuse_target(args.config, target):
        print(f"fabgen fix: {why}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        found = repair(loaded)
        if found is None:
            print(f"fabgen fix: {args.config} already builds; nothing to fix")
            return EXIT_OK
        write_fixed(loaded, found, target)
    except NoRepair as err:
        print(f"fabgen fix: {args.config}: nothing fix can find builds: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as err:
        if args.debug:
            raise
        print(f"fabgen fix: cannot write {target}: {err.strerror or err}", file=sys.stderr)
        return EXIT_FAILED
    except Exception as err:  # a bug: say so plainly, keep the traceback for --debug
        _reraise_signal(err)
        if args.debug:
            raise
        print(
            f"fabgen fix: internal error ({type(err).__name__}: {err}); {target} was not "
            "written. Run again with --debug for the traceback, and please report it.",
            file=sys.stderr,
        )
        return EXIT_FAILED
    said = refusal_of(loaded, found.refusal, picture=False).text
    print(f"fabgen fix: {args.config} was refused: {said}")
    for note in found.notes:
        print(f"  {note}")
    print(f"  wrote {target} (loaded back and pre-flown: it builds)")
    return EXIT_OK


def _run(args: argparse.Namespace) -> int:
    """The command of parsed arguments; returns the exit status."""
    if args.command == "new":
        return _new(args.type, args.path)
    if args.command == "schema":
        sys.stdout.write(schema_text())
        return EXIT_OK
    if args.command == "view":
        return _view(args)
    if args.command == "sweep":
        return _sweep(args)
    from fabgen.config import ConfigError, load_config

    try:
        loaded = load_config(args.config)
    except ConfigError as err:
        print(str(err), file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.command == "fix":
        return _fix(loaded, args)
    return _check_or_make(loaded, args)


@contextmanager
def _threads_used(threads: int | None) -> Iterator[None]:
    """``--threads`` for the block (nothing set without it)."""
    if threads is None:
        yield
        return
    from fabgen.fabrication.threads import using_threads

    with using_threads(threads):
        yield


def _check_or_make(loaded, args: argparse.Namespace) -> int:
    """``fabgen check`` or ``fabgen make`` of a loaded config; returns the exit status."""
    from fabgen.errors import FabgenError
    from fabgen.pipeline import make, planned_files, preflight

    progress = None
    try:
        formats = _formats(args.formats) if args.formats else None
        if formats is False:
            return EXIT_BAD_INPUT
        if args.command == "check":
            plan = preflight(loaded, formats=formats)
            files = planned_files(loaded, formats, plan)
            print(_plan_text(plan, files, args.output or loaded.output_dir))
            return EXIT_OK
        progress = None if args.quiet else _Progress(sys.stderr)
        with _threads_used(args.threads):
            result = make(loaded, args.output, progress, formats=formats)
        if progress:
            progress.done()
    except FabgenError as err:
        if args.debug:
            raise
        if progress:
            progress.done()  # the refusal starts its own line on a terminal
        folder = None if args.quiet else (getattr(args, "output", None) or loaded.output_dir)
        print(_refusal(loaded, err, folder), file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as err:
        if args.debug:
            raise
        print(_write_failure(err, args.output or loaded.output_dir), file=sys.stderr)
        return EXIT_FAILED
    except Exception as err:  # a bug: say so plainly, keep the traceback for --debug
        _reraise_signal(err)  # a signal, turned into another error on its way up
        if args.debug:
            raise
        print(
            f"fabgen: internal error ({type(err).__name__}: {err}); nothing was written. "
            "Run again with --debug for the traceback, and please report it.",
            file=sys.stderr,
        )
        return EXIT_FAILED
    return _after_make(loaded, args, result)


def _after_make(loaded, args: argparse.Namespace, result) -> int:
    """Tidy, print, open and judge (``--strict``) what ``make`` wrote."""
    _drop_stale_problem(loaded, result.output_dir)
    if not args.quiet:
        print(_summary(result))
    if args.open:
        _open_report(result.output_dir / "report.html")
    if args.strict and (reasons := _strict_failures(result.report)):
        for reason in reasons:
            print(f"fabgen: --strict: {reason}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _sweep(args: argparse.Namespace) -> int:
    """``fabgen sweep``: status 0 when every design has a record (refused and failed ones
    included, counted in the summary); 2 for a bad sweep file or an unreachable scheduler."""
    from fabgen.config import load_sweep
    from fabgen.errors import FabgenError
    from fabgen.sweep.outputs import summary_text
    from fabgen.sweep.run import run_sweep

    try:
        spec = load_sweep(args.sweep)
    except FabgenError as err:
        print(str(err), file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.workers is not None and args.workers < 1:
        print(f"fabgen sweep: --workers {args.workers}: give 1 or more", file=sys.stderr)
        return EXIT_BAD_INPUT
    quiet = (lambda progress: None) if args.quiet else None
    try:
        result = run_sweep(
            spec,
            args.output,
            scheduler=args.scheduler,
            workers=args.workers,
            progress=quiet,
            retry_failed=args.retry_failed,
        )
    except FabgenError as err:  # the scheduler cannot be reached, or was lost
        print(f"fabgen sweep: {err.message}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as err:
        print(_write_failure(err, args.output or spec.output_dir), file=sys.stderr)
        return EXIT_FAILED
    print(summary_text(spec, result))
    return EXIT_OK


def _view(args: argparse.Namespace) -> int:
    """``fabgen view``: serve and rebuild until Ctrl-C or SIGTERM, which end it with status 0
    (stopping is how a view ends); 2 if the config file is missing or the port is taken."""
    from fabgen.view import HOST, LiveView

    if not args.config.is_file():
        print(f"fabgen view: {args.config}: no such file", file=sys.stderr)
        return EXIT_BAD_INPUT
    formats = _formats(args.formats) if args.formats else None
    if formats is False:
        return EXIT_BAD_INPUT
    try:
        live = LiveView(
            args.config, args.output, args.port, _say, _reraise_signal, formats=formats or None
        )
    except OSError as err:
        print(
            f"fabgen view: --port {args.port}: cannot listen on {HOST}:{args.port} "
            f"({err.strerror or err}); leave --port out for a free port",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    try:
        live.run()
    except (KeyboardInterrupt, _Terminated):
        how = "terminated" if signal.SIGTERM in _RECEIVED else "interrupted"
        print(f"fabgen view: {how}; stopped; {_KEPT}", file=sys.stderr)
    return EXIT_OK


def _say(line: str) -> None:
    """A line of the view on stdout, at once (a test or a pipe reads the URL from it)."""
    print(line, flush=True)


def entry() -> None:
    """The ``fabgen`` command: :func:`main`, then exit with its status.

    After an interrupt the process leaves without the interpreter's finalisation: CPython
    remembers a KeyboardInterrupt that passed through code an extension module runs while it
    is imported, and at exit would kill itself with SIGINT even though :func:`main` handled it
    (seen as status -2 instead of 130 for about half the Ctrl-Cs during the imports). The
    staging folder is gone by then and the streams are flushed here.
    """
    status = main()
    # the work is done (or cleaned up): a Ctrl-C during the interpreter's exit has nothing
    # left to stop, and would otherwise end the process by SIGINT after a complete build
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if status in (EXIT_INTERRUPTED, EXIT_TERMINATED) or _RECEIVED:  # also a stopped view
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    sys.exit(status)


if __name__ == "__main__":
    entry()
