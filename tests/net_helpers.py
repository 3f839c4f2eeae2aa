"""Loopback helpers for the tests that start servers (the rerun web viewer)."""

import socket

from cablesim.sinks.rerun_sink import port_open

__all__ = ["free_port", "port_open"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def web_run(scenario: str, duration: str, out, web_port: int, grpc_port: int, *extra: str, stderr=None):
    """``cablesim run SCENARIO --rerun-web`` on the given ports, as a subprocess."""
    import subprocess
    import sys

    cmd = [
        sys.executable,
        "-m",
        "cablesim.cli",
        "run",
        scenario,
        "--duration",
        duration,
        "--out",
        str(out),
        *extra,
        "--rerun-web",
        "--rerun-web-port",
        str(web_port),
        "--rerun-grpc-port",
        str(grpc_port),
    ]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=stderr, text=True)
