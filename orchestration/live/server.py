"""The server behind the page on 127.0.0.1: a small tornado app.

    GET /            the page (web/page.html)
    GET /page.js     its script (web/page.js)
    GET /uplot/...   the plotting library (uPlot, installed from npm by `make venv`)
    WS  /data        one tab's data (tab.py)

For a run (`cosim run --live`) it is its own process, started before the
run: `python -m orchestration.live.server --port N` binds the port and
prints `PORT n` (or `ERROR text`) as its first line, then reads one JSON
line on stdin ({"ring": ring spec, "meta": ...}) once the run's columns are
known, serves until stdin closes. Being another process, neither its work
nor its Python lock (GIL) ever stands in the step loop's way (README.md:
the measurement that chose this). `cosim view` calls serve() in its own
process."""

import argparse
import errno
import json
import logging
import os
import sys
import threading
from pathlib import Path

ADDRESS = "127.0.0.1"
WEB = Path(__file__).resolve().parent / "web"
UPLOT = WEB / "node_modules" / "uplot" / "dist"


def bind(port):
    """The listening sockets for port (0: any free one) -> (sockets, port);
    raises OSError with a readable text when the port cannot be had."""
    from tornado.netutil import bind_sockets

    try:
        sockets = bind_sockets(port, ADDRESS)
    except OSError as e:
        if e.errno == errno.EADDRINUSE:
            raise OSError(e.errno, f"port {port} on {ADDRESS} is in use") from None
        raise OSError(e.errno, f"cannot listen on {ADDRESS}:{port}: {e.strerror or e}") from None
    return sockets, sockets[0].getsockname()[1]


def missing_library():
    """None, or what to do when the page's plotting library is not installed."""
    if (UPLOT / "uPlot.iife.min.js").is_file():
        return None
    return (f"the live page's plotting library is not installed ({UPLOT} is missing): run `make venv` "
            f"(it runs `npm ci` in {WEB}; needs Node.js's npm)")


def app(make_provider, live, page=None):
    """The tornado application of the page; make_provider() gives each tab its
    data. page: the HTML served at / instead of web/page.html (then no data)."""
    from tornado.web import Application, RequestHandler, StaticFileHandler

    from .tab import Tab

    class Page(RequestHandler):
        def get(self):
            self.set_header("Cache-Control", "no-store")
            self.write(page if page is not None else (WEB / "page.html").read_bytes())

    logging.getLogger("tornado.access").setLevel(logging.ERROR)
    routes = [(r"/", Page)]
    if make_provider is not None:
        routes += [(r"/(page\.js)", StaticFileHandler, {"path": str(WEB)}),
                   (r"/uplot/(.*)", StaticFileHandler, {"path": str(UPLOT)}),
                   (r"/data", Tab, {"make_provider": make_provider, "live": live})]
    return Application(routes, websocket_max_message_size=1 << 20)


def serve(sockets, make_provider, live, page=None):
    """Serve the page on the listening sockets from the current IOLoop (start the loop to run it)."""
    from tornado.httpserver import HTTPServer

    server = HTTPServer(app(make_provider, live, page))
    server.add_sockets(sockets)
    return server


def serve_ring(sockets, spec, meta):
    from .live_data import RingData

    return serve(sockets, lambda: RingData(spec, meta), True)


def main(argv=None):
    p = argparse.ArgumentParser(prog="orchestration.live.server")
    p.add_argument("--port", type=int, default=0)
    p.add_argument("--cpus", default="", help="comma-separated CPUs to run on (the run's are not among them)")
    args = p.parse_args(argv)
    try:
        os.nice(5)  # the smaller CPU share beside the run (its session, so its autogroup); a woken
        # step still waits for the server's slice to end (README: what makes a step late)
    except OSError:
        pass
    if args.cpus:  # every thread, those the imports started too
        for tid in os.listdir("/proc/self/task"):
            os.sched_setaffinity(int(tid), {int(c) for c in args.cpus.split(",")})
    if (why := missing_library()) is not None:
        print(f"ERROR {why}", flush=True)
        return 2
    try:
        sockets, port = bind(args.port)
    except OSError as e:
        print(f"ERROR {e.strerror}", flush=True)
        return 2
    print(f"PORT {port}", flush=True)
    line = sys.stdin.readline()
    if not line.strip():
        return 0
    order = json.loads(line)
    from tornado.ioloop import IOLoop

    loop = IOLoop.current()
    serve_ring(sockets, order["ring"], order["meta"])

    def watch_stdin():  # the run closes our stdin when it ends (or dies)
        sys.stdin.read()
        loop.add_callback(loop.stop)

    threading.Thread(target=watch_stdin, daemon=True).start()
    loop.start()
    try:  # the run removes it too; this covers a run that was killed
        os.unlink(order["ring"]["path"])
    except FileNotFoundError:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
