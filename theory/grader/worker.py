"""The worker: the process that runs a submission, and the few pieces it shares with the grader.

This file runs in two places. The grading side imports it (``theory.grader.worker``) for the
message framing and the plain encoding of values. The worker process loads it standalone,
by path, so that neither the ``theory`` package nor its folder can be imported there, and
calls :func:`worker_entry`, which

1. reads its configuration from the grader (the only message it unpickles with globals
   allowed, because the grader wrote it);
2. confines itself (:func:`confine`): when it was started in new namespaces it hides the
   grader's files behind private mounts, makes every other mount read-only and gives itself
   a private ``/tmp``; then it drops to the sandbox's own user id, with no capabilities, no
   way to gain privileges (``PR_SET_NO_NEW_PRIVS``), a process-count limit, and a signal
   that kills it if its parent dies;
3. limits its address space and the size of any file it writes, loads the submission (a
   ``.py`` file is executed as a module; a notebook's cells are run one by one in an
   IPython shell, as Jupyter runs them), and answers calls until the grader closes the pipe.

Messages are framed pickles over two pipes. What the worker sends is plain data (tuples,
lists, str, bytes, numbers): arrays travel as (dtype, shape, bytes), and the grading side
unpickles with an unpickler that refuses every global (``theory.grader.sandbox``).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import pickle
import re
import resource
import select
import struct
import sys
import time
import traceback
from typing import Any

#: Attributes read off an object a function returns (a PlanningResult, ControlResult,
#: TabularDQNResult or PredictionResult, or a look-alike).
RESULT_FIELDS = (
    "V",
    "policy",
    "Q",
    "iterations",
    "residuals",
    "history",
    "episode_returns",
    "episode_lengths",
    "initial_actions",
    "Q_history",
)


# ---------------------------------------------------------------------------- plain encoding
def encode(x: Any, depth: int = 0) -> Any:
    """``x`` as plain, global-free data (used on both sides)."""
    import numpy as np

    if depth > 6:
        return ("bad", "nested too deeply")
    if x is None:
        return ("none",)
    if isinstance(x, bool | np.bool_):
        return ("bool", bool(x))
    if isinstance(x, int | np.integer):
        return ("int", int(x))
    if isinstance(x, float | np.floating):
        return ("float", float(x))
    if isinstance(x, str):
        return ("str", x[:10_000])
    if isinstance(x, np.ndarray):
        if x.dtype.kind not in "biuf":
            return ("bad", f"an array of dtype {x.dtype}")
        return ("nd", x.dtype.str, tuple(int(n) for n in x.shape), x.tobytes())
    if isinstance(x, np.random.Generator):
        # Its state, not its stream: a function may draw from it, so it is never compared.
        return (
            "rng",
            type(x.bit_generator).__name__,
            encode(x.bit_generator.state, depth + 1),
        )
    if type(x).__name__ == "TabularEnv":
        model = (x.P, x.R_sas, x.initial, x.terminal, x.gamma)
        return ("env", *(encode(f, depth + 1) for f in model))
    if type(x).__name__ in ("ConstantSchedule", "LinearSchedule", "InverseSchedule"):
        return ("schedule", type(x).__name__, encode(dict(vars(x)), depth + 1))
    if type(x).__name__ == "Node" and hasattr(x, "children") and hasattr(x, "untried"):
        # A search tree's node (reference.mcts.Node): its statistics and its children, by action.
        try:
            kids = [
                (int(a), encode(c, depth + 1))
                for a, c in list(dict(x.children).items())[:1000]
            ]
            stats = (
                x.state,
                x.to_play,
                x.mover,
                x.terminal,
                x.N,
                x.Q,
                x.prior,
                x.untried,
                x.expanded,
            )
            return ("node", *(encode(v, depth + 1) for v in stats), kids)
        except Exception:  # noqa: BLE001 - a look-alike whose attributes are not a node's
            return ("bad", f"an object of type {type(x).__name__}")
    if type(x).__name__ == "TabularMDP":
        return (
            "mdp",
            encode(x.P, depth + 1),
            encode(x.R, depth + 1),
            encode(x.gamma, depth + 1),
        )
    if hasattr(x, "tocsr") and hasattr(x, "shape"):
        m = x.tocsr()
        return (
            "csr",
            encode(np.asarray(m.data), depth + 1),
            encode(np.asarray(m.indices), depth + 1),
            encode(np.asarray(m.indptr), depth + 1),
            tuple(int(n) for n in m.shape),
        )
    if isinstance(x, list | tuple) and not hasattr(x, "_fields"):
        return (
            "list" if isinstance(x, list) else "tuple",
            [encode(v, depth + 1) for v in x[:10_000]],
        )
    if isinstance(x, dict):
        return (
            "dict",
            [(str(k), encode(v, depth + 1)) for k, v in list(x.items())[:1000]],
        )
    if hasattr(x, "__array__") and not isinstance(x, type):
        try:  # a jax or other array type: read it as numpy
            return encode(np.asarray(x), depth + 1)
        except Exception:  # noqa: BLE001 - whatever a foreign array raises, it is not an array here
            return ("bad", f"an object of type {type(x).__name__}")
    fields = {
        f: encode(getattr(x, f), depth + 1) for f in RESULT_FIELDS if hasattr(x, f)
    }
    if fields:
        return ("obj", type(x).__name__, fields)
    return ("bad", f"an object of type {type(x).__name__}")


# ---------------------------------------------------------------------------- framing
def send(fd: int, obj: Any, deadline: float | None = None) -> None:
    data = pickle.dumps(obj, protocol=4)
    buf = memoryview(struct.pack(">Q", len(data)) + data)
    while buf:
        if deadline is not None:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([], [fd], [], left)[1]:
                raise TimeoutError
        n = os.write(fd, buf[: 1 << 16])
        buf = buf[n:]


def recv_bytes(fd: int, n: int, deadline: float | None) -> bytes:
    chunks, got = [], 0
    while got < n:
        if deadline is not None:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([fd], [], [], left)[0]:
                raise TimeoutError
        chunk = os.read(fd, min(n - got, 1 << 20))
        if not chunk:
            raise EOFError
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


#: Largest message either side accepts (bytes).
MAX_MESSAGE = 64 * 2**20


def recv_frame(fd: int, deadline: float | None) -> bytes:
    (n,) = struct.unpack(">Q", recv_bytes(fd, 8, deadline))
    if n > MAX_MESSAGE:
        raise EOFError(f"a message of {n} bytes")
    return recv_bytes(fd, n, deadline)


# ---------------------------------------------------------------------------- confinement
# Linux constants (include/uapi/linux/mount.h, prctl.h, capability.h).
MS_RDONLY, MS_NOSUID, MS_NODEV, MS_NOEXEC = 1, 2, 4, 8
MS_REMOUNT, MS_BIND, MS_REC = 32, 4096, 16384
MS_NOATIME, MS_NODIRATIME, MS_RELATIME, MS_STRICTATIME = 1024, 2048, 1 << 21, 1 << 24
PR_SET_PDEATHSIG, PR_CAPBSET_DROP, PR_SET_NO_NEW_PRIVS = 1, 24, 38
_MOUNT_OPTION_FLAGS = {
    "nosuid": MS_NOSUID,
    "nodev": MS_NODEV,
    "noexec": MS_NOEXEC,
    "noatime": MS_NOATIME,
    "nodiratime": MS_NODIRATIME,
    "relatime": MS_RELATIME,
}
#: The folders every user may write to on a usual Linux system, each given a private,
#: small tmpfs in the worker's mount namespace.
SCRATCH = ("/tmp", "/var/tmp", "/dev/shm", "/run/lock")


def _libc() -> Any:
    return ctypes.CDLL(None, use_errno=True)


def _check(result: int, what: str) -> None:
    if result != 0:
        err = ctypes.get_errno()
        raise OSError(err, f"{what}: {os.strerror(err)}")


def _mount(
    libc: Any,
    source: str | None,
    target: str,
    fstype: str | None,
    flags: int,
    data: str = "",
) -> None:
    enc = os.fsencode
    result = libc.mount(
        enc(source) if source else None,
        enc(target),
        enc(fstype) if fstype else None,
        flags,
        enc(data) if data else None,
    )
    _check(result, f"mount {target}")


def _mount_points() -> list[tuple[str, int]]:
    """(mount point, the flags to keep on a remount) of every mount, from mountinfo."""
    points = []
    with open("/proc/self/mountinfo") as f:
        for line in f:
            fields = line.split()
            # \040 is a space, and so on
            point = fields[4].encode().decode("unicode_escape")
            flags = 0
            for opt in fields[5].split(","):
                flags |= _MOUNT_OPTION_FLAGS.get(opt, 0)
            points.append((point, flags))
    return points


def _blocked_ancestor(path: str, uid: int) -> str | None:
    """The outermost folder above ``path`` that user ``uid`` may not enter (None if none)."""
    parts = path.strip("/").split("/")
    for i in range(len(parts)):
        folder = "/" + "/".join(parts[:i])
        st = os.stat(folder)
        can_enter = st.st_mode & 0o001 or (st.st_uid == uid and st.st_mode & 0o100)
        if not can_enter:
            return folder
    return None


def _inside(path: str, folder: str) -> bool:
    return path == folder or path.startswith(folder.rstrip("/") + "/")


def confine(spec: dict[str, Any]) -> list[str]:  # pragma: no cover - runs in the worker
    """Confine this process as ``spec`` says; return what could not be done (for the report).

    With ``spec["namespaces"]`` the process is the first of new PID, mount, network, IPC and
    UTS namespaces, and root in them (really, or in a user namespace):

    - each folder in ``spec["expose"]`` (the Python installation and the project) stays
      readable: a folder above it that the sandbox user may not enter (``/root``, mode 700)
      is covered by an empty tmpfs, and the exposed folder is bound back at its own path;
    - the scratch folders (:data:`SCRATCH`) get private tmpfs mounts of limited size, with
      the worker's home and working folder in ``/tmp``;
    - every other mount is remounted read-only, in this namespace only.

    Then, as in every mode, the process drops to ``spec["uid"]`` (when given), loses every
    capability and the right to gain privileges, and limits its processes.
    """
    import signal

    libc = _libc()
    problems: list[str] = []
    uid, gid = spec.get("uid"), spec.get("gid")
    if spec["namespaces"]:
        check_uid = uid if uid is not None else os.getuid()
        expose = sorted(
            {os.path.realpath(p) for p in spec["expose"] if os.path.isdir(p)}
        )
        keep = {p: os.open(p, os.O_PATH | os.O_DIRECTORY) for p in expose}
        covers: set[str] = {
            s for s in SCRATCH if os.path.isdir(s) and not os.path.islink(s)
        }
        for p in expose:
            blocked = _blocked_ancestor(p, check_uid)
            if blocked is not None:
                covers.add(blocked)
        covers = {
            c for c in covers if not any(o != c and _inside(c, o) for o in covers)
        }
        writable = set()
        for cover in sorted(covers):
            scratch = cover in SCRATCH
            _mount(
                libc,
                "tmpfs",
                cover,
                "tmpfs",
                MS_NOSUID | MS_NODEV,
                "size=64m,mode=1777" if scratch else "size=1m,mode=755",
            )
            if scratch:
                writable.add(cover)
            for p in expose:
                if _inside(p, cover) and not any(
                    q != p and _inside(p, q) for q in expose
                ):
                    os.makedirs(p, mode=0o755, exist_ok=True)
                    _mount(libc, f"/proc/self/fd/{keep[p]}", p, None, MS_BIND | MS_REC)
        for fd in keep.values():
            os.close(fd)
        failed = []
        for point, flags in reversed(_mount_points()):
            if point in writable or _inside(point, "/proc"):
                continue
            try:
                _mount(
                    libc, None, point, None, MS_REMOUNT | MS_BIND | MS_RDONLY | flags
                )
            except OSError:
                failed.append(point)
        if failed:
            problems.append(
                f"{len(failed)} mounts could not be made read-only ({', '.join(failed[:3])} ...)"
            )
        for folder in ("/tmp/home", "/tmp/work"):
            os.makedirs(folder, mode=0o700, exist_ok=True)
            if uid is not None:
                os.chown(folder, uid, gid if gid is not None else uid)
    os.chdir(spec["workdir"])
    if uid is not None:
        g = gid if gid is not None else uid
        os.setgroups([])
        os.setresgid(g, g, g)
        os.setresuid(uid, uid, uid)
    elif spec["namespaces"]:
        # Root of a user namespace: keep the uid (no other is mapped) and drop every capability.
        for cap in range(64):
            if libc.prctl(PR_CAPBSET_DROP, cap, 0, 0, 0) != 0:
                break
        # _LINUX_CAPABILITY_VERSION_3, this thread
        header = (ctypes.c_uint32 * 2)(0x20080522, 0)
        data = (ctypes.c_uint32 * 6)()  # effective, permitted, inheritable: all empty
        _check(libc.capset(header, data), "capset")
    _check(libc.prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0), "prctl(PR_SET_NO_NEW_PRIVS)")
    # Changing the uid cleared the parent-death signal: set it again.
    _check(
        libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0),
        "prctl(PR_SET_PDEATHSIG)",
    )
    if spec.get("nproc"):
        n = int(spec["nproc"])
        resource.setrlimit(resource.RLIMIT_NPROC, (n, n))
    return problems


# ---------------------------------------------------------------------------- the worker
def _load(
    submission: dict[str, Any],
) -> tuple[dict[str, Any], set[str]]:  # pragma: no cover
    """Run the submission; return its namespace and the names that were there before it ran.

    A ``.py`` file runs as a module named ``submission``. A notebook's code cells run in
    order in an IPython shell, as "Run all" in Jupyter runs them: ``display``, magics and
    ``!`` commands behave as they do there, and the first cell that raises stops loading.
    Raises :class:`LoadError` with a message for the report.
    """
    filename = submission["filename"]
    cells = submission["cells"]
    if submission["kind"] != "ipynb":
        namespace: dict[str, Any] = {"__name__": "submission", "__file__": filename}
        try:
            code = compile(cells[0], filename, "exec")
        except SyntaxError as exc:
            raise LoadError(
                f"the submission has a syntax error at line {exc.lineno}: {exc.msg}"
            ) from None
        try:
            exec(code, namespace)
        except BaseException as exc:  # noqa: BLE001 - anything the submission raises while loading
            text = "".join(traceback.format_exception_only(type(exc), exc)).strip()
            raise LoadError(
                f"loading the submission raised {text}{where(exc, filename)}"
            ) from None
        return namespace, {"__name__", "__file__", "__builtins__"}
    from IPython.core.interactiveshell import InteractiveShell
    from traitlets.config import Config

    config = Config()
    config.HistoryManager.enabled = False
    config.InteractiveShell.colors = "nocolor"

    class NotebookShell(InteractiveShell):
        def enable_gui(self, gui: Any = None) -> None:
            """No event loop to start: figures render inline, as in a Jupyter kernel."""

    shell = NotebookShell.instance(config=config)
    before = set(shell.user_ns)
    for number, cell in enumerate(cells, 1):
        result = shell.run_cell(cell, store_history=False)
        error = result.error_before_exec or result.error_in_exec
        if error is not None:
            if isinstance(error, SyntaxError):
                raise LoadError(
                    f"code cell {number} has a syntax error at line {error.lineno}: {error.msg}"
                )
            text = "".join(traceback.format_exception_only(type(error), error)).strip()
            tb = traceback.extract_tb(error.__traceback__)
            frames = [f for f in tb if f.filename.startswith("<ipython")]
            line = f" (line {frames[-1].lineno} of the cell)" if frames else ""
            raise LoadError(f"code cell {number} raised {text}{line}")
    return shell.user_ns, before


class LoadError(Exception):
    """The submission could not be loaded; the message is for the report."""


def where(exc: BaseException, filename: str) -> str:
    frames = [
        f for f in traceback.extract_tb(exc.__traceback__) if f.filename == filename
    ]
    return (
        f" (File {filename!r}, line {frames[-1].lineno}, in {frames[-1].name})"
        if frames
        else ""
    )


_JAX_IMPORT = re.compile(r"^\s*(import jax\b|from jax\b)", re.M)


# pragma: no cover - runs in the worker
def _worker_main(req_fd: int, res_fd: int) -> None:
    config = pickle.loads(recv_frame(req_fd, None))
    try:
        problems = confine(config["confine"]) if config.get("confine") else []
    except OSError as exc:
        send(res_fd, ("setup-error", f"the sandbox could not be set up: {exc}", []))
        return
    if config.get("project_root"):
        sys.path[:] = [p for p in sys.path if p not in ("", ".")]
        sys.path.insert(0, config["project_root"])

    try:
        import numpy as np
        import scipy.sparse as sp

        from reference import TabularMDP, exploration
        from reference.envs import TabularEnv
        from reference.mcts import Node
    except ImportError as exc:
        last = (str(exc).strip().splitlines() or [type(exc).__name__])[-1][:300]
        send(
            res_fd,
            (
                "setup-error",
                f"the sandbox user cannot import the grader's packages: {last}",
                [],
            ),
        )
        return

    def vm_bytes() -> int:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmSize:"):
                    return int(line.split()[1]) * 1024
        return 0

    # A submission that imports jax gets jax started here, before the limit: it reserves about
    # 1.3 GB of address space, 0.3 GB at import and 1 GB at its first operation (the CPU
    # client; measured: under a limit of the worker's size + 1024 MB, the first jax operation
    # dies with SIGSEGV), and memory_mb is meant for what the submission allocates, not for
    # the runtime it uses.
    # Its compilation caches are cleared whenever a call leaves the worker with less than half
    # of memory_mb to spare: eager jax compiles every operation for every new shape, and over
    # a grading's thousands of calls on Hypothesis's shapes the caches grew to 1.7 GB resident
    # (3 GB of address space), where clearing after every call keeps 0.3 GB but compiles
    # everything again (a grading of 11 functions: 2.5 minutes instead of 25 s).
    clear_jax_caches = None
    if _JAX_IMPORT.search("\n".join(config["submission"]["cells"])):
        with contextlib.suppress(ImportError):
            import jax.numpy

            jax.numpy.zeros(1).block_until_ready()
            clear_jax_caches = jax.clear_caches

    limit = vm_bytes() + config["memory_mb"] * 2**20
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    resource.setrlimit(resource.RLIMIT_FSIZE, (config["max_file"], config["max_file"]))
    _, cpu_hard = resource.getrlimit(resource.RLIMIT_CPU)

    def rebuild(x: Any) -> Any:
        tag = x[0]
        if tag == "nd":
            return np.frombuffer(x[3], dtype=np.dtype(x[1])).reshape(x[2]).copy()
        if tag == "csr":
            data, indices, indptr = (rebuild(v) for v in x[1:4])
            return sp.csr_array((data, indices, indptr), shape=x[4])
        if tag == "mdp":
            return TabularMDP(rebuild(x[1]), rebuild(x[2]), rebuild(x[3]))
        if tag == "env":
            return TabularEnv(*(rebuild(f) for f in x[1:6]))
        if tag == "rng":
            rng = np.random.Generator(getattr(np.random, x[1])())
            rng.bit_generator.state = rebuild(x[2])
            return rng
        if tag == "schedule":
            return getattr(exploration, x[1])(**rebuild(x[2]))
        if tag == "node":
            node = Node.__new__(Node)
            slots = (
                "state",
                "to_play",
                "mover",
                "terminal",
                "N",
                "Q",
                "prior",
                "untried",
                "expanded",
            )
            for slot, v in zip(slots, x[1:10], strict=True):
                setattr(node, slot, rebuild(v))
            node.children = {a: rebuild(c) for a, c in x[10]}
            return node
        if tag in ("list", "tuple"):
            items = [rebuild(v) for v in x[1]]
            return items if tag == "list" else tuple(items)
        if tag == "dict":
            return {k: rebuild(v) for k, v in x[1]}
        if tag == "none":
            return None
        return x[1]

    submission = config["submission"]
    try:
        namespace, before = _load(submission)
    except LoadError as exc:
        send(res_fd, ("load-error", str(exc), problems))
        return
    defined = {}
    for key, val in list(namespace.items()):
        if key.startswith("_") or key in before:
            continue
        if callable(val):
            module = str(getattr(val, "__module__", "") or "")
            defined[key] = (
                "function from reference"
                if module.startswith("reference")
                else "function"
            )
        else:
            defined[key] = type(val).__name__
    send(res_fd, ("loaded", defined, problems))

    filename = submission["filename"]
    while True:
        try:
            request = pickle.loads(recv_frame(req_fd, None))
        except EOFError:
            return
        _, name, args_enc, kwargs_enc = request
        args = [rebuild(a) for a in args_enc]
        kwargs = {k: rebuild(v) for k, v in kwargs_enc.items()}
        used = resource.getrusage(resource.RUSAGE_SELF)
        cpu = int(used.ru_utime + used.ru_stime) + int(config["time_limit"]) + 2
        resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu_hard))
        fn = namespace.get(name)
        try:
            if not callable(fn):
                raise NameError(f"the submission defines no function {name!r}")
            out = fn(*args, **kwargs)
            reply = (
                "ok",
                encode(out),
                "",
                "",
                [encode(a) for a in args],
                {k: encode(v) for k, v in kwargs.items()},
            )
        except BaseException as exc:  # noqa: BLE001 - a student function may raise anything
            msg = "".join(traceback.format_exception_only(type(exc), exc)).strip()
            if isinstance(exc, SystemExit):
                msg = f"called sys.exit({exc.code!r}), which ends nothing here"
            reply = (
                "raised",
                ("none",),
                (msg[:2000] + where(exc, filename)),
                type(exc).__name__,
                [encode(a) for a in args],
                {k: encode(v) for k, v in kwargs.items()},
            )
        send(res_fd, reply)
        if (
            clear_jax_caches is not None
            and vm_bytes() > limit - config["memory_mb"] * 2**19
        ):
            clear_jax_caches()


# pragma: no cover - in the worker
def worker_entry(req_fd: int, res_fd: int, out_fd: int) -> None:
    """Serve calls until the grading side closes the pipe, then exit without cleanup.

    ``out_fd`` is the grader's capture file: the worker's standard output and error.
    """
    os.dup2(out_fd, 1)
    os.dup2(out_fd, 2)
    os.close(out_fd)
    try:
        _worker_main(req_fd, res_fd)
    finally:
        os._exit(0)
