"""The Bokeh server behind the page (page.py) on 127.0.0.1.

For a run (`cosim run --live`) it is its own process, started before the
run: `python -m orchestration.live.server --port N` binds the port and
prints `PORT n` (or `ERROR text`) as its first line, then reads one JSON
line on stdin ({"ring": ring spec, "meta": ...}) once the run's columns are
known, serves until stdin closes. Being another process, neither its work
nor its Python lock (GIL) ever stands in the step loop's way (README.md:
the measurement that chose this).

`serve(sockets, make_provider, live)` is the one place the Bokeh server is
made; `cosim view` calls it in its own process."""

import argparse
import errno
import json
import logging
import os
import sys
import threading

ADDRESS = "127.0.0.1"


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


PLOTS = ("bokeh", "bokeh-widgets")  # the BokehJS bundles a page of figures and Divs needs
TABLES = PLOTS + ("bokeh-tables",)  # ... and one with a DataTable


def serve_app(sockets, port, make_doc, io_loop=None, bundles=PLOTS):
    """Serve the Bokeh document make_doc(doc) fills at http://127.0.0.1:port/
    on the current (or given) tornado IOLoop; returns the server (start the
    loop to run it). The page loads only the given BokehJS bundles: Bokeh's
    server would send all five (3.9 MB, of which MathJax 1.8 MB), and parsing
    them is most of a page's load in a browser with little CPU."""
    from bokeh.application import Application
    from bokeh.application.handlers.function import FunctionHandler
    from bokeh.server.server import BaseServer
    from bokeh.server.tornado import BokehTornado
    from tornado.httpserver import HTTPServer
    from tornado.ioloop import IOLoop

    logging.getLogger("bokeh").setLevel(logging.ERROR)  # e.g. "Failed sending message as connection was closed"
    logging.getLogger("tornado").setLevel(logging.ERROR)
    origins = [f"{host}:{port}" for host in ("localhost", ADDRESS)]
    # unused sessions (a closed tab) are dropped after 5 s instead of Bokeh's 15

    class Tornado(BokehTornado):
        def resources(self, absolute_url=None):
            return super().resources(absolute_url).clone(components=list(bundles))

    tornado_app = Tornado({"/": Application(FunctionHandler(make_doc))}, extra_websocket_origins=origins,
                          check_unused_sessions_milliseconds=2000, unused_session_lifetime_milliseconds=5000)
    http = HTTPServer(tornado_app)
    http.add_sockets(sockets)
    server = BaseServer(io_loop or IOLoop.current(), tornado_app, http)
    server.start()
    return server


def serve(sockets, port, make_provider, live, io_loop=None):
    """The page (page.py) of the provider make_provider() gives each tab."""
    from .page import build

    def make_doc(doc):
        provider = make_provider()
        build(doc, provider, live)
        if hasattr(provider, "close"):
            doc.on_session_destroyed(lambda context: provider.close())

    return serve_app(sockets, port, make_doc, io_loop)


def serve_ring(sockets, port, spec, meta, io_loop=None):
    from .live_data import RingData

    return serve(sockets, port, lambda: RingData(spec, meta), True, io_loop)


def main(argv=None):
    p = argparse.ArgumentParser(prog="orchestration.live.server")
    p.add_argument("--port", type=int, default=0)
    args = p.parse_args(argv)
    try:
        os.nice(5)  # the run's process goes first when the cores are busy
    except OSError:
        pass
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
    serve_ring(sockets, port, order["ring"], order["meta"], loop)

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
