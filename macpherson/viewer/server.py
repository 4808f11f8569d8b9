"""The live viewer: meshcat's server on 127.0.0.1 in a subprocess, showing a sweep.

:class:`LiveViewer` (a context manager) and :func:`serve` (until Ctrl-C) start the server as a
subprocess, ``python -m macpherson.viewer.server``, whose entry point is this module's
``__main__``: meshcat's ZMQ/WebSocket bridge listening on the loopback interface only and
answering only requests addressed to it by a loopback name.
"""

from __future__ import annotations

import contextlib
import io
import os
import select
import signal
import subprocess
import sys
import threading
import time
import webbrowser
from collections.abc import Callable, Mapping
from pathlib import Path

import meshcat
import zmq
from meshcat.animation import Animation

from macpherson.exceptions import ViewerError
from macpherson.model.model import SuspensionModel
from macpherson.solve.sweep import SweepResult
from macpherson.viewer.animation import (
    GhostInput,
    check_fps,
    check_sweep,
    ghost_transforms,
    show_sweep,
)

__all__ = ["LOOPBACK", "LOOPBACK_NAMES", "STOP_SIGNALS", "Draw", "LiveViewer", "serve"]

#: What draws a scene into the live visualizer and returns its animation (e.g. the axle's:
#: ``lambda vis: show_axle_event(vis, axle_model, event)``); the default draws the sweep.
Draw = Callable[[meshcat.Visualizer], Animation]

#: The only address the live server listens on.
LOOPBACK = "127.0.0.1"
#: Host names the live server answers to (with its own port), in ``Host`` and ``Origin``.
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")
#: Signals that stop :func:`serve` as Ctrl-C does (the server ended, then return).
STOP_SIGNALS = ("SIGTERM", "SIGHUP")
#: Seconds between two looks of the server subprocess at its parent.
_WATCHDOG_PERIOD = 0.25


def _allowed_hosts(port: int) -> frozenset[str]:
    """``Host`` header values of the server on ``port`` (lower case)."""
    return frozenset(f"{name}:{port}" for name in LOOPBACK_NAMES)


def _request_allowed(host: str | None, origin: str | None, port: int) -> bool:
    """A request addressed to the loopback server on ``port``: ``Host`` one of the loopback
    names with that port, and ``Origin``, if sent, ``http://`` and one of those too. Refuses
    DNS rebinding (a page of ``evil.example`` whose name now resolves to 127.0.0.1 sends
    ``Host: evil.example:PORT``) and other sites' pages opening the WebSocket."""
    allowed = _allowed_hosts(port)
    if host is None or host.strip().lower() not in allowed:
        return False
    if origin is None:
        return True
    scheme, sep, rest = origin.strip().lower().partition("://")
    return scheme == "http" and bool(sep) and rest.rstrip("/") in allowed


def _loopback_only(handler: type) -> type:
    """``handler`` refusing (403) requests not addressed to the loopback server."""
    import tornado.web

    class Handler(handler):
        def prepare(self):
            port = self.application.settings["loopback_port"]
            headers = self.request.headers
            if not _request_allowed(headers.get("Host"), headers.get("Origin"), port):
                raise tornado.web.HTTPError(403, "not a loopback request for port %s", port)
            return super().prepare()

        def check_origin(self, origin):  # WebSocket: prepare() has checked it
            return True

    Handler.__name__ = Handler.__qualname__ = f"Loopback{handler.__name__}"
    return Handler


def _watch_parent(parent: int) -> None:
    """Exit this process when ``parent`` is gone: its end of our stdin closed (it exited,
    was killed, or closed the pipe), or we were re-parented. Runs in a daemon thread."""
    while True:
        if os.getppid() != parent:
            os._exit(0)
        if os.name != "posix":  # select() takes sockets only: the parent id alone
            time.sleep(_WATCHDOG_PERIOD)
            continue
        ready, _, _ = select.select([0], [], [], _WATCHDOG_PERIOD)
        if ready and not os.read(0, 4096):
            os._exit(0)


def _bridge_main(argv: list[str] | None = None) -> None:
    """Entry point of the server subprocess: meshcat's ZMQ/websocket bridge, listening on
    127.0.0.1 only (meshcat's own ``main`` binds the web server to every interface) and
    answering only requests addressed to it by a loopback name (:func:`_request_allowed`).
    With ``--parent PID`` it exits as soon as that process is gone (:func:`_watch_parent`)."""
    import argparse

    import tornado.web
    from meshcat.servers import zmqserver

    p = argparse.ArgumentParser(prog="python -m macpherson.viewer.server")
    p.add_argument("--port", type=int, default=None)
    p.add_argument("--parent", type=int, default=None)
    args = p.parse_args(argv)
    if args.parent is not None:
        threading.Thread(target=_watch_parent, args=(args.parent,), daemon=True).start()

    class _LoopbackBridge(zmqserver.ZMQWebSocketBridge):
        def make_app(self):
            # meshcat's two routes, each behind the Host/Origin check
            app = tornado.web.Application(
                [
                    (
                        r"/static/(.*)",
                        _loopback_only(zmqserver.StaticFileHandlerNoCache),
                        {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML},
                    ),
                    (r"/", _loopback_only(zmqserver.WebSocketHandler), {"bridge": self}),
                ],
                loopback_port=None,
            )
            listen = app.listen

            def listen_on_loopback(port, **kw):
                app.settings["loopback_port"] = port
                return listen(port, address=LOOPBACK, **kw)

            app.listen = listen_on_loopback
            return app

    # the ZMQ socket binds to host (127.0.0.1); the web server through make_app above
    bridge = _LoopbackBridge(host=LOOPBACK, port=args.port)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


def _read_line(proc: subprocess.Popen, deadline: float) -> str:
    line = b""
    while not line.endswith(b"\n"):
        left = deadline - time.monotonic()
        if left <= 0 or proc.poll() is not None:
            break
        ready, _, _ = select.select([proc.stdout], [], [], min(left, 0.2))
        if ready:
            ch = os.read(proc.stdout.fileno(), 1)
            if not ch:
                break
            line += ch
    return line.decode("utf-8", "replace").strip()


class LiveViewer:
    """meshcat's server on 127.0.0.1 showing a sweep, as a context manager.

    Starts the server as a subprocess (``python -m macpherson.viewer.server``) in its own process
    group, connects a ``meshcat.Visualizer`` to it, draws the scene and loads the animation.
    :meth:`close` (or leaving the ``with`` block) ends the server's process group and waits
    for it. The server never outlives this process: it watches the pipe of its stdin, which
    closes when this process ends however it ends (even by SIGKILL), and its parent id.

    Attributes:
        url: The page to open, ``http://127.0.0.1:PORT/static/``.
        zmq_url: Where the server takes drawing commands, ``tcp://127.0.0.1:PORT``.
        vis: The connected visualizer.
        process: The server subprocess.
        animation: The animation sent.

    Args:
        model, result, fps, ghosts, ghost_scale: As :func:`animate_sweep`.
        port: Web port (default: the first free one from 7000).
        timeout: Seconds to wait for the server to start.
        draw: Draws another scene instead of the sweep (:data:`Draw`; ``model`` and
            ``result`` are then not used): check its arguments before.

    Raises:
        ViewerError: bad arguments, or the server did not start (port in use...).
    """

    def __init__(
        self,
        model: SuspensionModel | None = None,
        result: SweepResult | None = None,
        *,
        port: int | None = None,
        fps: float = 30.0,
        ghosts: Mapping[str, GhostInput] | None = None,
        ghost_scale: float = 1.0,
        timeout: float = 30.0,
        draw: Draw | None = None,
    ):
        if draw is None:
            fps = check_fps(fps)
            check_sweep(model, result)
            ghost_transforms(model, result, ghosts or {}, scale=ghost_scale)

            def draw(vis: meshcat.Visualizer) -> Animation:
                return show_sweep(
                    vis, model, result, fps=fps, ghosts=ghosts, ghost_scale=ghost_scale
                )

        self.process: subprocess.Popen | None = None
        self.vis: meshcat.Visualizer | None = None
        args = [
            sys.executable,
            "-u",
            "-m",
            "macpherson.viewer.server",
            "--parent",
            str(os.getpid()),
        ]
        if port is not None:
            args += ["--port", str(int(port))]
        env = dict(os.environ)
        here = str(Path(__file__).resolve().parents[2])
        env["PYTHONPATH"] = os.pathsep.join(p for p in (here, env.get("PYTHONPATH")) if p)
        self.process = subprocess.Popen(
            args,
            stdin=subprocess.PIPE,  # never written: it closes when we end (the watchdog)
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env=env,
            start_new_session=True,  # Ctrl-C in a terminal reaches us, and we end it
        )
        try:
            deadline = time.monotonic() + timeout
            zmq_line = _read_line(self.process, deadline)
            web_line = _read_line(self.process, deadline)
            if not (zmq_line.startswith("zmq_url=") and web_line.startswith("web_url=")):
                err = ""
                with contextlib.suppress(subprocess.TimeoutExpired):
                    self.process.wait(timeout=5)  # it may be exiting: let it say why
                if self.process.poll() is not None:
                    err = self.process.stderr.read().decode("utf-8", "replace").strip()
                    err = err.splitlines()[-1] if err else ""
                raise ViewerError(
                    "the meshcat server did not start"
                    + (f" on {LOOPBACK}:{port}" if port is not None else "")
                    + (f": {err}" if err else f" within {timeout:g} s")
                )
            self.url = web_line.partition("=")[2]
            self.zmq_url = zmq_url = zmq_line.partition("=")[2]
            # the server's pipes must not fill up: drain them in the background
            for stream in (self.process.stdout, self.process.stderr):
                threading.Thread(target=_drain, args=(stream,), daemon=True).start()
            with contextlib.redirect_stdout(io.StringIO()):  # it prints the URL itself
                window = meshcat.visualizer.ViewerWindow(
                    zmq_url=zmq_url, start_server=False, server_args=[]
                )
            window.zmq_socket.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
            self.vis = meshcat.Visualizer(window=window)
            self.animation = draw(self.vis)
        except BaseException:
            self.close()
            raise

    @property
    def pid(self) -> int:
        """Process id of the server."""
        return self.process.pid

    def close(self) -> None:
        """End the server's process group (SIGTERM, then SIGKILL after 5 s) and wait for
        the server."""
        if self.vis is not None:
            try:
                self.vis.window.zmq_socket.close(linger=0)
            except Exception:  # pragma: no cover - already closed
                pass
            self.vis = None
        proc = self.process
        if proc is None:
            return
        if proc.poll() is None:
            _signal_group(proc, kill=False)
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                _signal_group(proc, kill=True)
                proc.wait()
        _signal_group(proc, kill=True)  # anything the server itself left in its group
        if proc.stdin is not None:
            with contextlib.suppress(OSError):
                proc.stdin.close()

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _signal_group(proc: subprocess.Popen, *, kill: bool) -> None:
    """SIGTERM (or SIGKILL) to the process group of ``proc`` (its own: ``start_new_session``);
    where there are no process groups (Windows), to ``proc`` alone while it runs."""
    if not hasattr(os, "killpg"):
        if proc.poll() is None and kill:
            proc.kill()
        elif proc.poll() is None:
            proc.terminate()
        return
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGKILL if kill else signal.SIGTERM)


class _Stopped(Exception):
    """A stop signal (:data:`STOP_SIGNALS`) reached :func:`serve`."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise_stopped(signum: int, _frame) -> None:
    for name in STOP_SIGNALS:  # once: a second signal must not interrupt the shutdown
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_IGN)
    raise _Stopped(signum)


def _raise_interrupt(signum: int, _frame) -> None:
    raise KeyboardInterrupt


@contextlib.contextmanager
def _stop_signals(*, sigint: bool = False):
    """While it lives, SIGTERM and SIGHUP raise :class:`_Stopped`, and with ``sigint``
    SIGINT raises ``KeyboardInterrupt`` even where it was ignored (a command started in the
    background) (main thread only: a library caller in another thread keeps its own
    handlers)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    try:
        for name in STOP_SIGNALS:
            if hasattr(signal, name):
                sig = getattr(signal, name)
                previous[sig] = signal.signal(sig, _raise_stopped)
        if sigint:
            previous[signal.SIGINT] = signal.signal(signal.SIGINT, _raise_interrupt)
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _drain(stream) -> None:
    try:
        while stream.read(65536):
            pass
    except (OSError, ValueError):  # pragma: no cover - closed under us
        pass


def serve(
    model: SuspensionModel | None = None,
    result: SweepResult | None = None,
    *,
    port: int | None = None,
    fps: float = 30.0,
    ghosts: Mapping[str, GhostInput] | None = None,
    ghost_scale: float = 1.0,
    open_browser: bool = False,
    file=None,
    draw: Draw | None = None,
    name: str = "macpherson view",
    interrupt: bool = False,
) -> None:
    """Serve the animated sweep on http://127.0.0.1:PORT/static/ until Ctrl-C.

    Prints the URL, optionally opens it in the default browser, and on Ctrl-C, SIGTERM or
    SIGHUP (or if the server dies) ends the server process before returning: nothing is left
    running.

    Args:
        model, result, fps, ghosts, ghost_scale: As :func:`animate_sweep`.
        port: Web port (default: the first free one from 7000).
        open_browser: Open the page with :mod:`webbrowser`.
        file: Where to print (default ``sys.stdout``).
        draw: Draws another scene instead of the sweep (as :class:`LiveViewer`).
        name: The command named in the lines printed.
        interrupt: After Ctrl-C has stopped the server, raise ``KeyboardInterrupt`` again (a
            command then exits 130, interrupted); SIGTERM and SIGHUP still return.

    Raises:
        ViewerError: bad arguments; the server did not start or stopped by itself.
    """
    out = sys.stdout if file is None else file
    viewer = None
    with _stop_signals(sigint=interrupt):
        try:
            viewer = LiveViewer(
                model, result, port=port, fps=fps, ghosts=ghosts, ghost_scale=ghost_scale, draw=draw
            )
            print(f"{name}: serving {viewer.url}  (Ctrl-C to stop)", file=out, flush=True)
            print(
                "# the animation is loaded paused: Open Controls > Animations > default > play",
                file=out,
                flush=True,
            )
            if open_browser:
                webbrowser.open(viewer.url, new=2)
            while viewer.process.poll() is None:
                time.sleep(0.2)
            raise ViewerError(
                f"the meshcat server stopped (exit status {viewer.process.returncode})"
            )
        except KeyboardInterrupt:
            print(f"{name}: stopped", file=out, flush=True)
            if interrupt:
                raise  # the finally clause has ended the server first
        except _Stopped as stop:
            print(f"{name}: stopped ({stop})", file=out, flush=True)
        finally:
            if viewer is not None:
                viewer.close()


if __name__ == "__main__":
    _bridge_main()
