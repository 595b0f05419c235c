"""The kernel's half of the seal: namespaces, a Landlock filesystem allowlist, a seccomp filter and
resource limits around each sealed worker (docs/architecture.md, "Sealed mode").

The fork server calls :func:`enter` in the child it forks for a trial, before any of the trial's
strategy code is unpickled; everything the worker forks or executes afterwards inherits all of it.

1. ``unshare``: new mount, PID, network, IPC and UTS namespaces (with a user namespace too when
   not root). The worker is PID 1 of its PID namespace: when it ends, the kernel kills every
   process it left behind. Its ``/proc`` is a fresh one of that namespace (no trusted process in
   it), ``/tmp`` and ``/dev/shm`` private ``tmpfs`` (Ray's session folder and the fork server's
   socket are not there), and its network namespace has no interface but a down loopback.
2. As root, it then becomes a user of its own (``WORKER_UID_BASE`` + its PID), with no
   capabilities; the process cap (``RLIMIT_NPROC``) then counts its own processes only.
3. Limits: ``RLIMIT_DATA`` (memory), ``RLIMIT_NPROC`` (processes and threads), no core files.
4. Landlock (``landlockpy``): reading and executing only under :func:`allowlist` (the
   interpreter, the standard library, the import path less the seal's files and folders, the
   system's shared libraries), writing only in its private ``/tmp``; no TCP; no signals to and
   no abstract sockets of processes outside the sandbox (Landlock's scopes).
5. seccomp (``pyseccomp``, libseccomp): ``ptrace``, ``process_vm_readv``/``writev``, new
   namespaces, mounts, ``bpf``, ``perf_event_open``, ``io_uring`` and a few more fail with EPERM.

:func:`missing` says which of these the running kernel (or Python) lacks; a sealed run then
refuses in one line (``--unsealed`` runs without the sandbox).
"""

from __future__ import annotations

import ctypes
import errno
import os
import resource
import sys
import sysconfig
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

CLONE_NEWNS, CLONE_NEWUTS, CLONE_NEWIPC = 0x00020000, 0x04000000, 0x08000000
CLONE_NEWUSER, CLONE_NEWPID, CLONE_NEWNET, CLONE_NEWCGROUP = 0x10000000, 0x20000000, 0x40000000, 0x02000000
NAMESPACES = CLONE_NEWNS | CLONE_NEWUTS | CLONE_NEWIPC | CLONE_NEWPID | CLONE_NEWNET
MS_NOSUID, MS_NODEV, MS_NOEXEC, MS_REC, MS_PRIVATE = 2, 4, 8, 0x4000, 0x40000
LANDLOCK_ABI = 6
"""Landlock ABI the sandbox needs: 4 for TCP rules, 6 for the signal and abstract-socket scopes."""
WORKER_UID_BASE = 1_500_000_000
"""Run as root, a worker becomes uid (and gid) ``WORKER_UID_BASE + its PID``: a user of its own."""
DENIED_SYSCALLS = (
    "ptrace", "process_vm_readv", "process_vm_writev", "kcmp", "pidfd_getfd", "mount", "umount2",
    "pivot_root", "chroot", "unshare", "setns", "open_by_handle_at", "name_to_handle_at", "bpf",
    "perf_event_open", "userfaultfd", "io_uring_setup", "io_uring_enter", "io_uring_register", "keyctl",
    "add_key", "request_key", "kexec_load", "kexec_file_load", "init_module", "finit_module",
    "delete_module", "swapon", "swapoff", "reboot", "iopl", "ioperm", "fsopen", "fsmount", "move_mount",
    "open_tree", "mount_setattr",
)
"""System calls a sealed worker cannot make (EPERM); ``clone3`` answers ENOSYS (libc falls back to
``clone``, whose namespace flags are refused)."""
SYSTEM_LIBRARIES = ("/lib", "/lib64", "/usr/lib", "/usr/lib64", "/usr/local/lib", "/etc/ld.so.cache",
                    "/usr/share/zoneinfo", "/etc/localtime")
DEVICES = ("/dev/null", "/dev/zero", "/dev/urandom", "/dev/random", "/dev/full")


class SandboxUnavailable(RuntimeError):
    """The kernel or the Python environment lacks a feature the sandbox needs (the message names it)."""


@dataclass(frozen=True)
class Limits:
    """memory_mb: ``RLIMIT_DATA`` of the worker and of each of its children; processes:
    ``RLIMIT_NPROC`` (threads count); tmp_mb: size of its private ``/tmp``."""

    memory_mb: int = 8192
    processes: int = 64
    tmp_mb: int = 512


def _libc() -> ctypes.CDLL:
    return ctypes.CDLL(None, use_errno=True)


def _check(result: int, what: str) -> int:
    if result < 0:
        err = ctypes.get_errno()
        raise SandboxUnavailable(f"{what} ({os.strerror(err)})")
    return result


def unshare(flags: int) -> None:
    """``unshare(2)`` (``os.unshare`` is Python 3.12's)."""
    _check(_libc().unshare(ctypes.c_int(flags)), "unshare of the worker's namespaces")


def _mount(source: str, target: str, kind: str | None, flags: int, data: str | None = None) -> None:
    libc = _libc()
    result = libc.mount(source.encode(), target.encode(), None if kind is None else kind.encode(),
                        ctypes.c_ulong(flags), None if data is None else data.encode())
    _check(result, f"mounting {kind or 'private'} at {target}")


def namespaces() -> int:
    """The flags of :func:`enter_namespaces`: a user namespace too unless root."""
    return NAMESPACES | (0 if os.geteuid() == 0 else CLONE_NEWUSER)


def enter_namespaces() -> None:
    """Unshare the worker's namespaces (its next child is PID 1 of the new PID namespace)."""
    uid, gid = os.geteuid(), os.getegid()
    unshare(namespaces())
    if uid != 0:  # map ourselves to root of the new user namespace
        with open("/proc/self/setgroups", "w") as fh:
            fh.write("deny")
        with open("/proc/self/uid_map", "w") as fh:
            fh.write(f"0 {uid} 1")
        with open("/proc/self/gid_map", "w") as fh:
            fh.write(f"0 {gid} 1")


PRIVATE = ("/tmp", "/dev/shm")
"""Folders a worker sees as empty ``tmpfs`` of its own (less what :func:`private_mounts` keeps)."""
MS_BIND, MS_RDONLY, MS_REMOUNT = 0x1000, 1, 0x20


def private_mounts(limits: Limits, keep: Iterable[str] = (), hide: Iterable[str] = ()) -> None:
    """In the new mount namespace (as PID 1 of the new PID namespace): a fresh ``/proc``, private
    ``/tmp`` and ``/dev/shm``, into which the paths of ``keep`` under them (import-path folders)
    are bound back, read-only; then each path of ``hide`` (but those folders themselves, fresh
    already) covered by an empty read-only folder or an empty file."""
    _mount("none", "/", None, MS_REC | MS_PRIVATE)
    _mount("proc", "/proc", "proc", MS_NOSUID | MS_NODEV | MS_NOEXEC)
    kept = [(path, os.open(path, os.O_PATH | os.O_CLOEXEC)) for path in keep
            if any(_under(path, folder) and path != folder for folder in PRIVATE) and os.path.exists(path)]
    for folder in PRIVATE:
        if os.path.isdir(folder):
            size = limits.tmp_mb if folder == "/tmp" else 64
            _mount("tmpfs", folder, "tmpfs", MS_NOSUID | MS_NODEV, f"size={size}m,mode=1777")
    for path, fd in kept:
        if os.path.isdir(f"/proc/self/fd/{fd}"):
            os.makedirs(path, exist_ok=True)
        else:
            os.makedirs(os.path.dirname(path), exist_ok=True)
            open(path, "a").close()
        _mount(f"/proc/self/fd/{fd}", path, None, MS_BIND | MS_REC)
        _mount("none", path, None, MS_BIND | MS_REC | MS_RDONLY | MS_REMOUNT)
        os.close(fd)
    empty = "/tmp/.sealed-empty"
    with open(empty, "w"):
        pass
    os.chmod(empty, 0o444)
    for path in hide:  # a private folder (a run folder of /tmp) is hidden already: it is fresh
        if os.path.islink(path) or not os.path.exists(path) or path in PRIVATE:
            continue
        if os.path.isdir(path):
            _mount("tmpfs", path, "tmpfs", MS_NOSUID | MS_NODEV | MS_NOEXEC | MS_RDONLY, "size=4k,mode=0555")
        else:
            _mount(empty, path, None, MS_BIND)


class _CapHeader(ctypes.Structure):
    _fields_ = [("version", ctypes.c_uint32), ("pid", ctypes.c_int)]


class _CapData(ctypes.Structure):
    _fields_ = [("effective", ctypes.c_uint32), ("permitted", ctypes.c_uint32), ("inheritable", ctypes.c_uint32)]


CAP_DAC_OVERRIDE = 1
PR_SET_KEEPCAPS, PR_CAPBSET_DROP, PR_CAP_AMBIENT, PR_CAP_AMBIENT_RAISE = 8, 24, 47, 2


def drop_privileges(uid: int) -> None:
    """As root: become a user of our own (``WORKER_UID_BASE`` + PID outside), no supplementary
    groups, and of root's capabilities keep only ``CAP_DAC_OVERRIDE`` (ambient, so children keep
    it): file permissions are Landlock's business here, and the interpreter may live under a
    folder only root may enter (``/root/.pyenv``). Not root: nothing to drop."""
    if os.geteuid() != 0:
        return
    libc = _libc()
    with open("/proc/sys/kernel/cap_last_cap") as fh:
        last = int(fh.read())
    for cap in range(last + 1):
        if cap != CAP_DAC_OVERRIDE:
            _check(libc.prctl(PR_CAPBSET_DROP, cap, 0, 0, 0), f"dropping capability {cap}")
    _check(libc.prctl(PR_SET_KEEPCAPS, 1, 0, 0, 0), "keeping capabilities across setuid")
    os.setgroups([])
    os.setresgid(uid, uid, uid)
    os.setresuid(uid, uid, uid)
    data = (_CapData * 2)()
    data[0].effective = data[0].permitted = data[0].inheritable = 1 << CAP_DAC_OVERRIDE
    _check(libc.capset(ctypes.byref(_CapHeader(0x20080522, 0)), data), "setting the worker's capabilities")
    _check(libc.prctl(PR_CAP_AMBIENT, PR_CAP_AMBIENT_RAISE, CAP_DAC_OVERRIDE, 0, 0), "ambient CAP_DAC_OVERRIDE")


def set_limits(limits: Limits) -> None:
    memory = limits.memory_mb << 20
    resource.setrlimit(resource.RLIMIT_DATA, (memory, memory))
    resource.setrlimit(resource.RLIMIT_NPROC, (limits.processes, limits.processes))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def _under(path: str, folder: str) -> bool:
    return path == folder or path.startswith(folder.rstrip(os.sep) + os.sep)


def _grant(root: str, denied: list[str], out: list[str], listed: list[str]) -> None:
    """Add ``root`` to ``out``, or, when a denied path lies under it, list it in ``listed`` and
    grant each of its entries but the denied ones (recursively)."""
    if any(_under(root, d) for d in denied):
        return
    if not any(_under(d, root) for d in denied):
        out.append(root)
        return
    try:
        entries = os.listdir(root)
    except OSError:
        return
    listed.append(root)
    for name in entries:
        _grant(os.path.join(root, name), denied, out, listed)


def denied(seal: Any) -> list[str]:
    """The paths a :class:`~pbrl_bench.sealed.audit.Seal` names: its folders, its modules' source
    files with their bytecode, and the folder of each that is a package."""
    paths = [folder for _, folder in seal.folders]
    for _, file in seal.files:
        paths.append(file)
        folder, name = os.path.split(file)
        if name == "__init__.py":
            paths.append(folder)
        cache = os.path.join(folder, "__pycache__")
        stem = name.rsplit(".", 1)[0] + "."
        if os.path.isdir(cache):
            paths += [os.path.join(cache, n) for n in os.listdir(cache) if n.startswith(stem)]
    return paths


def import_roots() -> list[str]:
    """The interpreter, its standard library and every folder of the import path."""
    paths = [os.path.dirname(os.path.realpath(sys.executable)), os.path.realpath(sys.executable)]
    for key in ("stdlib", "platstdlib", "purelib", "platlib"):
        if sysconfig.get_paths().get(key):
            paths.append(sysconfig.get_paths()[key])
    paths += [p or os.getcwd() for p in sys.path]
    # editable installs name their source folders in a finder module, not on sys.path
    for finder in (m for name, m in list(sys.modules.items()) if name.startswith("__editable__")):
        paths += [str(p) for p in getattr(finder, "MAPPING", {}).values()]
    return paths


def allowlist(denied: Iterable[str], roots: Iterable[str] | None = None) -> tuple[list[str], list[str]]:
    """``(readable, listable)`` real paths: :func:`import_roots` (or ``roots``) and the system's
    shared libraries, less every path under ``denied`` (files or folders); a folder above a denied
    path is only listable (its entries are granted one by one)."""
    denied = sorted({os.path.realpath(d) for d in denied})
    out: list[str] = []
    listed: list[str] = []
    seen: set[str] = set()
    for path in [*(import_roots() if roots is None else roots), *SYSTEM_LIBRARIES]:
        real = os.path.realpath(path)
        if real in seen or not os.path.exists(real) or real in ("/", "/proc", "/dev", *PRIVATE):
            continue
        seen.add(real)
        _grant(real, denied, out, listed)
    return sorted(set(out)), sorted(set(listed) - set(out))


def landlock(readable: Iterable[str], listable: Iterable[str] = ()) -> None:
    """Restrict this process and its future children to reading ``readable`` (and the devices)
    and listing ``listable``, writing in ``/tmp`` and ``/dev/shm``; no TCP; signals and abstract
    sockets scoped."""
    import landlockpy as ll

    read = ll.AccessFS.READ_FILE | ll.AccessFS.READ_DIR | ll.AccessFS.EXECUTE
    scopes = ll.Scope.SIGNAL | ll.Scope.ABSTRACT_UNIX_SOCKET
    with ll.Ruleset(handled_fs=ll.fs_for_abi(LANDLOCK_ABI), handled_net=ll.net_for_abi(LANDLOCK_ABI),
                    scoped=scopes, best_effort=False) as rules:
        for path in readable:
            if not os.path.exists(path):
                continue
            is_dir = os.path.isdir(path)
            rules.allow_path(path, read if is_dir else (ll.AccessFS.READ_FILE | ll.AccessFS.EXECUTE))
        for path in listable:
            if os.path.isdir(path):
                rules.allow_path(path, ll.AccessFS.READ_DIR)
        for device in DEVICES:
            if os.path.exists(device):
                rules.allow_path(device, ll.AccessFS.READ_FILE | ll.AccessFS.WRITE_FILE)
        rules.allow_path("/proc", ll.AccessFS.READ_FILE | ll.AccessFS.READ_DIR)
        for folder in PRIVATE:
            if os.path.isdir(folder):
                rules.allow_path(folder, ll.fs_for_abi(LANDLOCK_ABI) & ~ll.AccessFS.IOCTL_DEV)
        rules.restrict()


def seccomp() -> None:
    """Load the worker's seccomp filter (inherited by every child)."""
    try:
        import pyseccomp as sc
    except (ImportError, RuntimeError, OSError) as exc:
        raise SandboxUnavailable(f"seccomp through libseccomp ({exc})") from None
    flt = sc.SyscallFilter(sc.ALLOW)
    for name in DENIED_SYSCALLS:
        try:
            flt.add_rule(sc.ERRNO(errno.EPERM), name)
        except (OSError, ValueError, RuntimeError):  # a call this architecture does not have
            pass
    flt.add_rule(sc.ERRNO(errno.ENOSYS), "clone3")
    for flag in (CLONE_NEWNS, CLONE_NEWUSER, CLONE_NEWPID, CLONE_NEWNET, CLONE_NEWUTS, CLONE_NEWIPC,
                 CLONE_NEWCGROUP):
        flt.add_rule(sc.ERRNO(errno.EPERM), "clone", sc.Arg(0, sc.MASKED_EQ, flag, flag))
    flt.load()


def confine(paths: tuple[list[str], list[str]], limits: Limits, uid: int) -> None:
    """Steps 2-5 of the module's list, in this process (PID 1 of its namespaces, mounts made);
    ``paths``: :func:`allowlist`'s; ``uid``: the user it becomes when root."""
    import landlockpy  # noqa: F401 - loaded while the system's library search still works
    try:
        import pyseccomp  # noqa: F401 - ctypes.util.find_library runs ldconfig
    except (ImportError, RuntimeError, OSError) as exc:
        raise SandboxUnavailable(f"seccomp through libseccomp ({exc})") from None
    drop_privileges(uid)
    set_limits(limits)
    landlock(*paths)
    seccomp()


def missing() -> str | None:
    """The first feature the sandbox needs that this machine lacks, in a few words; None when all
    are there. Cheap checks only; :func:`probe` tries the whole sandbox in a child."""
    if not sys.platform.startswith("linux"):
        return f"Linux namespaces, Landlock and seccomp (this is {sys.platform})"
    try:
        import landlockpy
    except ImportError:
        return "the landlockpy package (pip install landlockpy)"
    abi = landlockpy.abi_version()
    if abi < LANDLOCK_ABI:
        return (f"Landlock ABI {LANDLOCK_ABI} (this kernel offers {abi or 'none'}; Linux 6.12 or later, "
                "booted with landlock among its LSMs)")
    try:
        import pyseccomp  # noqa: F401
    except (ImportError, RuntimeError, OSError) as exc:
        return f"seccomp through libseccomp ({exc})"
    return None


def probe() -> str | None:
    """Fork a child that enters the whole sandbox; None when it could, else what failed."""
    reason = missing()
    if reason:
        return reason
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(read)
        message = b""
        try:
            uid = WORKER_UID_BASE + os.getpid() % 1_000_000_000
            enter_namespaces()
            inner = os.fork()
            if inner == 0:
                try:
                    private_mounts(Limits())
                    confine(allowlist([]), Limits(), uid)
                    os.write(write, b"ok")
                except BaseException as exc:  # noqa: BLE001 - reported to the parent
                    os.write(write, str(exc).encode()[:500] or type(exc).__name__.encode())
                finally:
                    os._exit(0)
            os.waitpid(inner, 0)
        except BaseException as exc:  # noqa: BLE001
            message = str(exc).encode()[:500]
            os.write(write, message)
        os._exit(0)
    os.close(write)
    chunks = []
    while chunk := os.read(read, 4096):
        chunks.append(chunk)
    os.close(read)
    os.waitpid(pid, 0)
    answer = b"".join(chunks).decode(errors="replace")
    return None if answer == "ok" else (answer or "the sandbox's probe ended without a word")
