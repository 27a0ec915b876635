"""``fabgen view``: build a config, serve its report on 127.0.0.1, rebuild on every save.

Three threads: the main one builds (one build at a time, so that Ctrl-C reaches the build
and the staging folder is cleaned up as in ``make``), a watcher (``watchfiles``) that asks
for a build when the config or its points' file (CSV or drawing) is saved, and the standard
library's HTTP server. The page polls ``/__fabgen/build`` (a long poll, answered when the
state moves) and reloads itself when the build number moves. A refused design, a config
error or an internal error is shown as a page of its own; the files on disk stay those of
the last good build (``make`` writes all or nothing), and ``report.html`` on disk is exactly
as ``make`` wrote it: the reload script is added only to what the server sends."""

from __future__ import annotations

import html
import json
import mimetypes
import os
import sys
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import parse_qs, unquote, urlsplit

__all__ = [
    "HOST",
    "STATUS_PATH",
    "BuildStatus",
    "LiveView",
    "problem_page",
    "served_file",
    "with_reload_script",
]

#: The view listens on the loopback interface only: it serves the design's files unguarded.
HOST = "127.0.0.1"
#: The endpoint the page polls: the build number and state, as JSON.
STATUS_PATH = "/__fabgen/build"
#: The longest the server holds a poll of the build number open, s (the page asks again).
LONG_POLL_S = 20.0
#: How long the page waits before asking again when the view does not answer, ms.
RETRY_MS = 2000
#: Wait after the first change of a save before building, ms: editors write in steps.
DEBOUNCE_MS = 200

Say = Callable[[str], None]


@dataclass(frozen=True)
class BuildStatus:
    """What the last finished build gave, and whether another one is running.

    Attributes:
        number: finished builds so far (0 before the first one ends); the page reloads when
            it changes.
        state: ``"ok"``, ``"refused"`` (the design), ``"config"`` (the file), ``"error"``
            (internal or writing), or ``"starting"`` before the first build ends.
        building: a build is running now.
        name: the design's name (the config file's stem until a config loads).
        text: the refusal or error, ``file:line: key: message``; a summary when ``ok``.
        details: further lines of a refusal (where in space, which points govern it).
        svg: the refusal's picture (``Refusal.svg``), or None.
        output_dir: the folder served: where the builds write.
    """

    number: int = 0
    state: str = "starting"
    building: bool = False
    name: str = ""
    text: str = ""
    details: list[str] = field(default_factory=list)
    svg: str | None = None
    output_dir: Path | None = None

    def as_json(self) -> dict:
        """What ``/__fabgen/build`` answers (no picture: the page asks only for the number)."""
        return {
            "build": self.number,
            "state": self.state,
            "building": self.building,
            "name": self.name,
            "text": self.text,
            "details": self.details,
        }


# ---------------------------------------------------------------------------------------------
# the pages


_RELOAD_JS = """(function () {
  var seen = %(build)d, building = false, badge = document.getElementById("fg-live");
  document.documentElement.dataset.fabgenBuild = String(seen);
  function show(text) { if (badge) badge.textContent = text; }
  // a long poll: the server answers when the build number or the building flag moves
  function tick() {
    fetch("%(status)s?build=" + seen + "&building=" + (building ? 1 : 0), { cache: "no-store" })
      .then(function (r) { return r.json(); })
      .then(function (s) {
        if (s.build !== seen) { show("reloading for build " + s.build); location.reload(); return; }
        building = s.building;
        show(building ? "rebuilding\u2026" : "live \u00b7 build " + seen);
        tick();
      })
      .catch(function () { show("view stopped"); setTimeout(tick, %(retry)d); });
  }
  tick();
})();"""

_BADGE_CSS = (
    "#fg-live{position:fixed;right:12px;bottom:12px;z-index:99;padding:4px 10px;"
    "border-radius:12px;background:#263238;color:#fff;font:12px system-ui,sans-serif;"
    "opacity:.85}"
)


def _reload_block(build: int) -> str:
    """The badge and the script that reloads the page when build ``build`` is superseded."""
    script = _RELOAD_JS % {"build": build, "status": STATUS_PATH, "retry": RETRY_MS}
    return (
        f'<style>{_BADGE_CSS}</style><div id="fg-live">live · build {build}</div>'
        f'<script id="fg-live-script">{script}</script>'
    )


def with_reload_script(page: str, build: int) -> str:
    """``page`` with the live badge and reload script before its last ``</body>``."""
    block = _reload_block(build)
    at = page.lower().rfind("</body>")
    return page + block if at < 0 else page[:at] + block + page[at:]


_PAGE_CSS = (
    "body{font:15px/1.45 system-ui,sans-serif;margin:0;color:#1c2430;background:#f6f7f9}"
    "header{padding:16px 24px;background:#b3261e;color:#fff}header.fg-wait{background:#455a64}"
    "h1{margin:0;font-size:20px}main{padding:16px 24px;max-width:1100px}"
    "pre{white-space:pre-wrap;background:#fff;border:1px solid #d0d5dc;padding:12px;"
    "border-radius:6px;font:13px/1.4 ui-monospace,monospace}"
    "#fg-problem-svg svg{max-width:100%;height:auto;background:#fff;border:1px solid #d0d5dc}"
    ".fg-muted{color:#5f6b7a}"
)

_HEADINGS = {
    "refused": "design refused",
    "config": "config error",
    "error": "build failed",
    "starting": "building",
}


def _inline_svg(svg: str) -> str:
    """An SVG document as an element to put in HTML: without its XML prolog and doctype."""
    text = svg.lstrip()
    for opener in ("<?xml", "<!DOCTYPE"):
        if text[: len(opener)].upper() == opener.upper():
            text = text[text.find(">") + 1 :].lstrip()
    return text


def problem_page(status: BuildStatus, config: Path, last_good: bool) -> str:
    """The page shown instead of the report when the last build did not give one.

    Args:
        status: the last build's status (``state`` not ``"ok"``).
        config: the config file, named in the hint.
        last_good: a ``report.html`` of an earlier build is in the output folder.
    """
    heading = _HEADINGS.get(status.state, status.state)
    head_class = ' class="fg-wait"' if status.state == "starting" else ""
    esc = html.escape
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{esc(status.name)} · {esc(heading)} · fabgen view</title>",
        f"<style>{_PAGE_CSS}</style></head><body>",
        f'<header{head_class}><h1 id="fg-heading">{esc(status.name)}: {esc(heading)}</h1></header>',
        "<main>",
    ]
    if status.state == "starting":
        parts.append('<p id="fg-building">The first build is running; this page follows it.</p>')
    else:
        parts.append(f'<pre id="fg-refusal">{esc(status.text)}</pre>')
    if status.details:
        items = "".join(f"<li>{esc(d)}</li>" for d in status.details)
        parts.append(f'<ul id="fg-details">{items}</ul>')
    if status.svg:
        parts.append(f'<div id="fg-problem-svg">{_inline_svg(status.svg)}</div>')
    if status.state != "starting":
        folder = esc(str(status.output_dir or "the output folder"))
        if last_good:
            kept = (
                f"The files in {folder} are those of the last good build "
                '(<a href="/report.html?last" id="fg-last-good">its report</a>).'
            )
        else:
            kept = f"No report is in {folder} yet."
        parts.append(
            f'<p class="fg-muted">{kept} Save {esc(str(config))} to build again;'
            " this page follows.</p>"
        )
    parts += ["</main>", _reload_block(status.number), "</body></html>"]
    return "\n".join(parts)


def served_file(root: Path, url_path: str) -> Path | None:
    """The file under ``root`` that a URL path names, or None (missing, or outside ``root``).

    Args:
        root: the output folder.
        url_path: the path of the request, percent-encoded, without its query.
    """
    parts = [p for p in unquote(url_path).split("/") if p not in ("", ".")]
    if any(p == ".." or "\\" in p or "\0" in p for p in parts):
        return None
    try:
        base = root.resolve()
        target = base.joinpath(*parts).resolve()  # symlinks followed, then checked
    except (OSError, RuntimeError, ValueError):
        return None
    if not target.is_relative_to(base) or not target.is_file():
        return None
    return target


# ---------------------------------------------------------------------------------------------
# the server


def _int(text: str) -> int:
    """An integer of a query, -1 if it is none (then any state is news)."""
    return int(text) if text.isdigit() else -1


class _Server(ThreadingHTTPServer):
    """The HTTP server; a request that fails is one line on stderr, not a traceback."""

    daemon_threads = True  # a poll held open does not hold up the exit

    def handle_error(self, request, client_address) -> None:
        err = sys.exc_info()[1]
        print(f"fabgen view: a request failed ({type(err).__name__}: {err})", file=sys.stderr)


def _status_body(view: LiveView, status, query: str) -> bytes:
    """The status as JSON; with ``build=N`` a long poll, answered once that state is out
    of date (or after :data:`LONG_POLL_S`)."""
    known = parse_qs(query)
    if "build" in known:
        seen = (_int(known["build"][0]), known.get("building", ["0"])[0] == "1")
        status = view.wait_status(seen, LONG_POLL_S)
    return json.dumps(status.as_json()).encode()


def _handler(view: LiveView) -> type[BaseHTTPRequestHandler]:
    """A request handler class that serves ``view``'s output folder and status."""

    class Handler(BaseHTTPRequestHandler):
        server_version = "fabgen-view"

        def log_message(self, format: str, *args) -> None:
            """Requests are not logged: every poll of the page would be a line."""

        def do_HEAD(self) -> None:
            self._answer(head=True)

        def do_GET(self) -> None:
            self._answer(head=False)

        def _answer(self, head: bool) -> None:
            try:
                self._route(head)
            except (BrokenPipeError, ConnectionResetError):
                pass  # the page went away mid-answer (a reload)
            except OSError:  # a file replaced as it was read (a build published): ask again
                body = b"the output folder is being replaced; reload\n"
                self._send(HTTPStatus.SERVICE_UNAVAILABLE, body, "text/plain", head)

        def _route(self, head: bool) -> None:
            url = urlsplit(self.path)
            status = view.status()
            if url.path == "/":
                self._send(HTTPStatus.FOUND, b"", "text/plain", head, {"Location": "/report.html"})
            elif url.path == STATUS_PATH:
                body = _status_body(view, status, url.query)
                self._send(HTTPStatus.OK, body, "application/json", head)
            elif url.path == "/report.html":
                self._send(HTTPStatus.OK, view.page(status, url.query).encode(), "text/html", head)
            elif (root := status.output_dir) and (path := served_file(root, url.path)):
                kind = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
                self._send(HTTPStatus.OK, path.read_bytes(), kind, head)
            else:
                self._send(HTTPStatus.NOT_FOUND, b"not found\n", "text/plain", head)

        def _send(
            self, code: HTTPStatus, body: bytes, kind: str, head: bool, extra: dict | None = None
        ) -> None:
            self.send_response(code)
            charset = "; charset=utf-8" if kind.startswith("text/") or "json" in kind else ""
            self.send_header("Content-Type", kind + charset)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")  # every build rewrites the files
            for k, v in (extra or {}).items():
                self.send_header(k, v)
            self.end_headers()
            if not head:
                self.wfile.write(body)

    return Handler


# ---------------------------------------------------------------------------------------------
# the view


class LiveView:
    """A config built on every save and served on ``127.0.0.1``.

    Args:
        config: the YAML config file.
        output: the output folder, else ``output.dir`` of the config (as ``make``).
        port: the port to listen on; 0 for a free one.
        say: where the view's lines go (the URL, one line per build).
        formats: the files to write, instead of ``output.formats``; html is always added.
        reraise: called with an unexpected exception before it is shown; raises
            ``KeyboardInterrupt`` where it stands for a signal (see ``cli._reraise_signal``).
    """

    def __init__(
        self,
        config: Path,
        output: Path | None = None,
        port: int = 0,
        say: Say = print,
        reraise: Callable[[Exception], None] | None = None,
        formats: list[str] | None = None,
    ) -> None:
        self.config = Path(config)
        self.formats = formats
        self.output = Path(output).resolve() if output is not None else None
        self.say = say
        self.reraise = reraise
        self._lock = threading.Condition()  # guards the status; notified when it changes
        self._status = BuildStatus(name=self.config.stem, output_dir=self.output)
        self._csv: Path | None = None
        #: the watched files as the last build read them (``_stamps``); None before it
        self._read_stamps: dict[Path, tuple[int, int] | None] | None = None
        self._wanted = threading.Event()
        self._stop = threading.Event()
        # binding here: a port in use is an OSError before anything runs
        self.server = _Server((HOST, port), _handler(self))

    @property
    def url(self) -> str:
        """The report's address."""
        return f"http://{HOST}:{self.server.server_address[1]}/report.html"

    def status(self) -> BuildStatus:
        """The current status (a snapshot)."""
        with self._lock:
            return self._status

    def wait_status(self, seen: tuple[int, bool], timeout: float) -> BuildStatus:
        """The status once its ``(number, building)`` differs from ``seen``, or after
        ``timeout`` seconds, or as the view stops."""

        def news() -> bool:
            s = self._status
            return self._stop.is_set() or (s.number, s.building) != seen

        with self._lock:
            self._lock.wait_for(news, timeout)
            return self._status

    def _set_status(self, status: BuildStatus) -> None:
        with self._lock:
            self._status = status
            self._lock.notify_all()

    # the pages ---------------------------------------------------------------------------

    def page(self, status: BuildStatus, query: str) -> str:
        """``/report.html``: the last good report with the reload script, or the problem page;
        ``?last`` asks for the last good report whatever the last build gave."""
        report = status.output_dir / "report.html" if status.output_dir else None
        have = report is not None and report.is_file()
        if have and (status.state == "ok" or query == "last"):
            return with_reload_script(report.read_text(encoding="utf-8"), status.number)
        if status.state == "ok":  # built, but the page is gone (deleted by hand)
            status = replace(status, state="error", text=f"{report} is missing; save to rebuild")
        return problem_page(status, self.config, have)

    # the watcher ---------------------------------------------------------------------------

    def watched(self) -> set[Path]:
        """The files whose saving starts a build: the config and its CSV file, each as given
        and as resolved (an editor may replace a link, or write to its target)."""
        files = [self.config] + ([self._csv] if self._csv else [])
        return {Path(os.path.abspath(f)) for f in files} | {f.resolve() for f in files}

    def _stamps(self) -> dict[Path, tuple[int, int] | None]:
        """``(mtime ns, size)`` of each watched file, None for a missing one."""
        out: dict[Path, tuple[int, int] | None] = {}
        for f in self.watched():
            try:
                st = f.stat()
                out[f] = (st.st_mtime_ns, st.st_size)
            except OSError:
                out[f] = None
        return out

    def _check_stamps(self) -> None:
        """Ask for a build if a watched file changed since the last build read it: a save
        made while the watcher was being set up (a new CSV folder) has no event."""
        with self._lock:
            if self._read_stamps is not None and self._stamps() != self._read_stamps:
                self._wanted.set()

    def _watch(self) -> None:
        """Ask for a build whenever a watched file changes, until the view stops."""
        from watchfiles import watch

        while not self._stop.is_set():
            files = self.watched()
            # folders, not files: an editor that saves by renaming replaces the file watched
            folders = sorted({f.parent for f in files if f.parent.is_dir()})
            if not folders:
                self._stop.wait(0.5)
                continue
            try:
                for changes in watch(
                    *folders,
                    watch_filter=lambda _change, path: Path(path) in self.watched(),
                    debounce=DEBOUNCE_MS,
                    stop_event=self._stop,
                    rust_timeout=500,
                    yield_on_timeout=True,
                    recursive=False,
                    raise_interrupt=False,
                ):
                    if changes:
                        self._wanted.set()
                    else:  # twice a second, and once the watch is in place
                        self._check_stamps()
                    if self.watched() != files:  # the CSV path changed: watch its folder
                        break
            except (OSError, RuntimeError):  # a folder went away; watch again what is left
                self._stop.wait(0.5)

    # the builds ----------------------------------------------------------------------------

    def _build(self) -> BuildStatus:
        """One build of the config as it is now, and what to show for it."""
        from fabgen.config import ConfigError, load_config
        from fabgen.errors import FabgenError
        from fabgen.pipeline import make
        from fabgen.refusal import refusal_of

        start = time.perf_counter()
        done = self.status().number + 1
        base = dict(number=done, building=False)
        try:
            loaded = load_config(self.config)
        except ConfigError as err:  # the name and folder stay those of the last good load
            return replace(
                self.status(), **base, state="config", text=str(err), details=[], svg=None
            )
        curve = loaded.config.curve
        # the points' file (CSV or drawing) is watched like the config
        csv = (self.config.parent / curve.path) if curve.type in ("csv", "file") else None
        if csv != self._csv:
            with self._lock:
                self._csv = csv
                self._read_stamps = self._stamps()  # only just read: a later save is new
        target = self.output or loaded.output_dir
        base |= dict(name=loaded.name, output_dir=target)
        # the view serves report.html, whatever else the config asks for
        formats = sorted(set(self.formats or loaded.config.output.formats) | {"html"})
        try:
            result = make(loaded, target, formats=formats)
        except FabgenError as err:
            r = refusal_of(loaded, err)
            return BuildStatus(**base, state="refused", text=r.text, details=r.details, svg=r.svg)
        except OSError as err:
            reason = err.strerror or str(err)
            text = (
                f"cannot write the output to {target}: {reason}; earlier results are as they were"
            )
            return BuildStatus(**base, state="error", text=text)
        except Exception as err:  # a bug: shown in the page, the view goes on
            if self.reraise:
                self.reraise(err)
            text = (
                f"internal error ({type(err).__name__}: {err}); nothing was written. "
                f"fabgen make --debug {self.config} gives the traceback; please report it.\n\n"
                + traceback.format_exc()
            )
            return BuildStatus(**base, state="error", text=text)
        r = result.report
        text = (
            f"{r['panels']} panels, designed at {r['fold_angle_deg']:.4g} deg "
            f"({time.perf_counter() - start:.1f} s)"
        )
        return BuildStatus(**base, state="ok", text=text)

    def _say_build(self, s: BuildStatus) -> None:
        first = s.text.splitlines()[0] if s.text else ""
        if s.state == "ok":
            self.say(f"fabgen view: build {s.number}: {first}")
        else:
            self.say(f"fabgen view: build {s.number}: {_HEADINGS[s.state]}:\n{s.text}")

    def run(self) -> None:
        """Serve and rebuild until interrupted (KeyboardInterrupt, or the CLI's SIGTERM
        exception, in the main thread) or :meth:`stop`; then close the server and stop the
        watcher."""
        threads = [
            threading.Thread(target=self.server.serve_forever, name="fabgen-serve", daemon=True),
            threading.Thread(target=self._watch, name="fabgen-watch", daemon=True),
        ]
        try:
            for t in threads:
                t.start()
            self.say(f"fabgen view: serving {self.url}; Ctrl-C stops")
            self._wanted.set()
            while not self._stop.is_set():
                # a timed wait: signals reach the main thread between the waits
                if not self._wanted.wait(0.25):
                    continue
                with self._lock:
                    self._wanted.clear()  # a save from now on asks for one more build
                    self._read_stamps = self._stamps()
                    self._set_status(replace(self._status, building=True))
                try:
                    status = self._build()
                except Exception as err:  # a bug of the view itself: shown, the view goes on
                    if self.reraise:
                        self.reraise(err)
                    status = replace(
                        self.status(),
                        number=self.status().number + 1,
                        building=False,
                        state="error",
                        text=f"internal error of the view: {traceback.format_exc()}",
                    )
                self._set_status(status)
                self._say_build(status)
        finally:
            self.close(threads)

    def stop(self) -> None:
        """Make :meth:`run` return after the build it is running (from another thread)."""
        with self._lock:
            self._stop.set()
            self._lock.notify_all()

    def rebuild(self) -> None:
        """Ask for a build, as a save does."""
        self._wanted.set()

    def close(self, threads: list[threading.Thread] = ()) -> None:
        """Stop the watcher and the server (and the polls it holds open); release the port."""
        self.stop()
        if threads and threads[0].is_alive():
            self.server.shutdown()
        self.server.server_close()
        for t in threads:
            t.join(timeout=5)
