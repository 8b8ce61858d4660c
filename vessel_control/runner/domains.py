"""
ROS domain ids claimed on this machine, so that runs spread over processes never meet.

A fleet spread over processes (:mod:`~vessel_control.runner.spread`) needs its topics to
cross processes, but not to reach a ROS graph in use or another such run: it takes a
domain id of its own, discovery limited to this host. An id is claimed with a lock file
in the system's temporary folder, created exclusively and holding the claimant's pid; a
dead claimant's file is taken over. The package's test suite claims its processes'
domains the same way, from the same pool, so that the two never share one either.
"""

import os
import tempfile

__all__ = ["DOMAIN_POOL", "DomainClaim", "claim_domain", "try_claim"]

#: The ids claimed: ROS 2 on Linux takes 0..101 with its default ports; 0 is the default a
#: user's own graph is on, and 1..9 are left to the benchmarks' processes.
DOMAIN_POOL = range(10, 102)


def _lock_path(domain, lock_dir):
    return os.path.join(lock_dir, f"vessel_control-domain-{domain}")


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True                       # someone else's process
    return True


def try_claim(domain, lock_dir=None):
    """
    Claim ``domain`` for this process; return its lock file, or None if it is held.

    A lock file whose process is gone is taken over.
    """
    path = _lock_path(domain, lock_dir or tempfile.gettempdir())
    for _ in range(2):
        try:
            handle = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                with open(path, encoding="ascii") as stream:
                    owner = int(stream.read() or 0)
            except (OSError, ValueError):
                return None               # being written, or not ours to judge
            if owner == os.getpid() or _alive(owner):
                return None
            try:
                os.remove(path)           # its claimant is gone
            except FileNotFoundError:
                pass
            continue
        os.write(handle, str(os.getpid()).encode("ascii"))
        os.close(handle)
        return path
    return None


class DomainClaim:
    """A claimed domain id (:attr:`domain`) and its lock file, released by :meth:`release`."""

    def __init__(self, domain, path):
        self.domain, self.path = domain, path

    def release(self):
        """Give the id back (removes the lock file); returns nothing."""
        if self.path is not None:
            try:
                os.remove(self.path)
            except FileNotFoundError:
                pass
            self.path = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


def claim_domain(pool=DOMAIN_POOL, lock_dir=None):
    """
    Claim a domain id of ``pool`` no other claimant on this machine holds.

    The search starts at an id set by the pid, so that processes started together
    seldom try the same ones.

    Returns
    -------
    DomainClaim

    Raises
    ------
    RuntimeError
        If every id of the pool is held.

    """
    pool = list(pool)
    start = os.getpid() % len(pool)
    for domain in pool[start:] + pool[:start]:
        path = try_claim(domain, lock_dir)
        if path is not None:
            return DomainClaim(domain, path)
    raise RuntimeError(f"every ROS domain id {pool[0]}..{pool[-1]} is held by another run "
                       f"on this machine (lock files vessel_control-domain-* in "
                       f"{lock_dir or tempfile.gettempdir()})")
