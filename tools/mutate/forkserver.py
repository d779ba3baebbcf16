"""A fork server for the per-mutant test commands: the libraries are imported once, not per mutant.

Each mutant's test command used to be a fresh ``python -m ...``, and of the 2 s a mutant cost,
1.3 s went to importing numpy, scipy, Hypothesis and sympy before the first theorem ran.
The driver now starts one server per copy of the project (:func:`serve`), which imports the
third-party modules the project imports (:func:`third_party_modules`), and no module of the
project. Each mutant's test command is this module's client::

    python -m tools.mutate.forkserver --socket PATH -- tools.mutate.run_theorems reference/td.py ...

The client (standard library only, so it starts in milliseconds) sends the module and its
arguments; the server forks; the child imports the project afresh, from the files cosmic-ray
has just mutated, runs the module as ``python -m`` would, and exits with its status, which
the client takes as its own. The child's output goes back to the client.

A child leads a process group of its own: if the client goes (cosmic-ray's timeout kills
it), the server kills the child's group, so that a mutant that hangs does not hold the server.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import runpy
import select
import signal
import socket
import struct
import subprocess
import sys
import traceback
from pathlib import Path

#: Top-level packages of the project: never imported by the server, always by the child.
PROJECT = ("reference", "theory", "tests", "tools", "book")

#: What the project imports, found by importing it in a throwaway process.
_PROBE = (
    "import sys, theory, theory.runner, tools.mutate.run_theorems, tools.mutate.targets\n"
    "import pytest\n"
    "print('\\n'.join(sys.modules))\n"
)


def third_party_modules(tree: Path, env: dict[str, str]) -> list[str]:
    """The modules (outside the project) that importing the project in ``tree`` loads, in order."""
    done = subprocess.run(
        [sys.executable, "-c", _PROBE],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return [
        name
        for name in done.stdout.split()
        if name.split(".")[0] not in PROJECT
        and name != "__main__"
        # Importing Hypothesis's pytest plugin marks Hypothesis as inside pytest's plugin
        # initialization until pytest configures it, which a theorem run never does: every
        # strategy would then warn, and run slower. pytest imports the plugin in the child.
        and "pytestplugin" not in name
    ]


# ------------------------------------------------------------------------------ framing
def _send(conn: socket.socket, payload: bytes) -> None:
    conn.sendall(struct.pack("!I", len(payload)) + payload)


def _receive(conn: socket.socket) -> bytes | None:
    """One framed message, or None when the peer has closed the connection."""
    header = _exactly(conn, 4)
    if header is None:
        return None
    data = _exactly(conn, struct.unpack("!I", header)[0])
    return data


def _exactly(conn: socket.socket, n: int) -> bytes | None:
    chunks = []
    while n:
        chunk = conn.recv(n)
        if not chunk:
            return None
        chunks.append(chunk)
        n -= len(chunk)
    return b"".join(chunks)


# ------------------------------------------------------------------------------ server
def serve(path: Path, preload: list[str]) -> None:
    """Import ``preload``, then run one request at a time on the unix socket at ``path``."""
    for name in preload:
        try:
            importlib.import_module(name)
        except (
            Exception
        ):  # a module that cannot be imported alone: the child will import it
            pass
    leaked = sorted(n for n in sys.modules if n.split(".")[0] in PROJECT[:3])
    if leaked:
        raise SystemExit(
            f"the server imported the project ({leaked[:5]}): mutants would not be seen"
        )
    if path.exists():
        path.unlink()
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    server.bind(str(path))
    server.listen(8)
    print(
        f"forkserver: {len(sys.modules)} modules loaded, listening on {path}",
        flush=True,
    )
    parent = os.getppid()
    server.settimeout(5.0)
    while True:
        try:
            conn, _ = server.accept()
        except TimeoutError:
            if os.getppid() != parent:  # the driver is gone (killed): so is its server
                return
            continue
        conn.settimeout(None)
        with conn:
            try:
                _handle(conn, server)
            except (BrokenPipeError, ConnectionResetError):
                pass


def _handle(conn: socket.socket, server: socket.socket) -> None:
    request = _receive(conn)
    if request is None:
        return
    job = json.loads(request)
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child
        server.close()
        conn.close()
        os.close(read_end)
        os.setpgid(0, 0)
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.dup2(write_end, 1)
        os.dup2(write_end, 2)
        os.close(write_end)
        os._exit(_run_module(job["module"], job["argv"], job["cwd"]))
    os.close(write_end)
    output = []
    poller = select.poll()
    poller.register(read_end, select.POLLIN | select.POLLHUP)
    poller.register(conn.fileno(), select.POLLIN | select.POLLHUP)
    alive = True
    while alive:
        for fd, _event in poller.poll():
            if fd == read_end:
                chunk = os.read(read_end, 65536)
                if chunk:
                    output.append(chunk)
                else:
                    alive = False
            else:  # the client went (or wrote, which it never does): stop the child
                try:
                    os.killpg(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                alive = False
    os.close(read_end)
    try:
        os.killpg(pid, signal.SIGKILL)  # grandchildren that outlive the child
    except ProcessLookupError:
        pass
    _, status = os.waitpid(pid, 0)
    code = os.waitstatus_to_exitcode(status)
    _send(
        conn,
        json.dumps(
            {"code": code, "output": b"".join(output).decode(errors="replace")}
        ).encode(),
    )


def _run_module(module: str, argv: list[str], cwd: str) -> int:
    """``python -m module *argv`` in this process; its exit status."""
    os.chdir(cwd)
    sys.argv = [module, *argv]
    sys.path.insert(0, cwd)
    try:
        runpy.run_module(module, run_name="__main__", alter_sys=True)
        code = 0
    except SystemExit as stop:
        code = (
            stop.code if isinstance(stop.code, int) else (0 if stop.code is None else 1)
        )
    except BaseException:
        traceback.print_exc()
        code = 1
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except ValueError:  # the module closed it (json.tool does)
            pass
    return code


# ------------------------------------------------------------------------------ client
def client(path: Path, module: str, argv: list[str]) -> int:
    """Have the server at ``path`` run ``python -m module *argv``; print its output, return its status."""
    conn = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    conn.connect(str(path))
    with conn:
        _send(
            conn,
            json.dumps({"module": module, "argv": argv, "cwd": os.getcwd()}).encode(),
        )
        reply = _receive(conn)
    if reply is None:
        print("forkserver: the server closed the connection without an answer")
        return 1
    answer = json.loads(reply)
    sys.stdout.write(answer["output"])
    sys.stdout.flush()
    return int(answer["code"])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="forkserver", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--socket", type=Path, required=True)
    parser.add_argument("--serve", action="store_true", help="be the server")
    parser.add_argument(
        "--preload", type=Path, help="with --serve: a file of module names"
    )
    parser.add_argument("command", nargs=argparse.REMAINDER, help="-- MODULE ARGS...")
    args = parser.parse_args(argv)
    if args.serve:
        names = args.preload.read_text().split() if args.preload else []
        serve(args.socket, names)
        return 0
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        parser.error("a module to run is needed: -- MODULE ARGS...")
    return client(args.socket, command[0], command[1:])


if __name__ == "__main__":
    sys.exit(main())
