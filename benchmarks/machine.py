"""
The machine a benchmark ran on, as measured at the start of the run.

Nothing here is written in: the CPU model comes from ``/proc/cpuinfo``, the number of
logical CPUs from :func:`os.cpu_count` (and those this process may run on from
:func:`os.sched_getaffinity`, a cgroup's CPU quota from ``/sys/fs/cgroup/cpu.max``), the
memory from ``/proc/meminfo``, the load from :func:`os.getloadavg`, and the versions
from the interpreter and the installed distributions.
"""

import base64
import hashlib
import importlib.metadata
import importlib.util
import os
import platform

__all__ = ["describe", "machine_info"]

#: Keys of ``/proc/cpuinfo`` that name the CPU, the most telling first (x86, then ARM).
_CPU_KEYS = ("model name", "Model", "Hardware", "cpu model")


def _read_lines(path):
    try:
        with open(path, encoding="utf-8") as handle:
            return handle.read().splitlines()
    except OSError:
        return []


def _cpu_model():
    fields = {}
    for line in _read_lines("/proc/cpuinfo"):
        name, _, value = line.partition(":")
        fields.setdefault(name.strip(), value.strip())
    for key in _CPU_KEYS:
        if fields.get(key):
            return fields[key]
    return platform.processor() or platform.machine() or None


def _meminfo_bytes(*names):
    found = {}
    for line in _read_lines("/proc/meminfo"):
        name, _, rest = line.partition(":")
        if name in names and rest.split():
            found[name] = int(rest.split()[0]) * 1024
    return [found.get(name) for name in names]


def _cpu_quota():
    """Return the cgroup v2 CPU quota in CPUs, or None where there is none."""
    lines = _read_lines("/sys/fs/cgroup/cpu.max")
    if not lines or len(lines[0].split()) != 2 or lines[0].split()[0] == "max":
        return None
    quota, period = lines[0].split()
    return int(quota) / int(period)


def _distribution_version(module):
    """Return the version of the installed distribution that provides ``module``."""
    names = importlib.metadata.packages_distributions().get(module, [])
    spec = importlib.util.find_spec(module)
    if not names or spec is None:
        return None
    try:
        with open(spec.origin, "rb") as handle:
            digest = hashlib.sha256(handle.read()).digest()
    except (OSError, TypeError):
        digest = None
    versions = []
    for name in dict.fromkeys(names):
        dist = importlib.metadata.distribution(name)
        versions.append(dist.version)
        # Several distributions may list the module's files: the one whose record
        # matches the file on disk is the one installed last.
        for path in dist.files or ():
            if path.hash and str(path).endswith(f"{module}/__init__.py") and digest is not None:
                recorded = base64.urlsafe_b64decode(path.hash.value + "==")
                if recorded == digest:
                    return dist.version
    return versions[0]


def machine_info():
    """
    Measure the machine: CPU, memory, load, operating system and versions.

    Returns
    -------
    dict
        ``cpu_model``, ``logical_cpus``, ``usable_cpus``, ``cpu_quota``,
        ``memory_total``, ``memory_available`` (bytes), ``load_average`` (1, 5 and
        15 min), ``system``, ``python``, ``numpy``, ``rclpy`` and ``rmw`` (None where
        not known or not installed).

    """
    import numpy as np
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    total, available = _meminfo_bytes("MemTotal", "MemAvailable")
    rclpy_version = rmw = None
    if importlib.util.find_spec("rclpy") is not None:
        rclpy_version = _distribution_version("rclpy")
        rmw = os.environ.get("RMW_IMPLEMENTATION")
        if not rmw:
            try:
                from rclpy.utilities import get_rmw_implementation_identifier
                rmw = get_rmw_implementation_identifier()
            except Exception:           # an rclpy without its C extension: no RMW known
                rmw = None
    return {"cpu_model": _cpu_model(), "logical_cpus": os.cpu_count(),
            "usable_cpus": usable, "cpu_quota": _cpu_quota(),
            "memory_total": total, "memory_available": available,
            "load_average": list(os.getloadavg()),
            "system": f"{platform.system()} {platform.release()}",
            "python": platform.python_version(), "numpy": np.__version__,
            "rclpy": rclpy_version, "rmw": rmw}


def describe(info):
    """
    Return the one-line description of a :func:`machine_info` for the report.

    Parameters
    ----------
    info : dict
        What :func:`machine_info` returned.

    Returns
    -------
    str
        ``"<CPU model>, <n> logical CPUs (<k> usable by this process), <x> GiB of memory
        (<y> GiB available), <system> <release>, Python <version>, numpy <version>, rclpy
        <version> (<RMW>)"``, every figure as measured; a part not known is left out.

    """
    parts = [info["cpu_model"] or "unknown CPU"]
    cpus = f"{info['logical_cpus']} logical CPUs"
    limits = []
    if info.get("usable_cpus") not in (None, info["logical_cpus"]):
        limits.append(f"{info['usable_cpus']} usable by this process")
    if info.get("cpu_quota") is not None:
        limits.append(f"a cgroup quota of {info['cpu_quota']:g} CPUs")
    parts.append(cpus + (f" ({', '.join(limits)})" if limits else ""))
    if info.get("memory_total"):
        memory = f"{info['memory_total'] / 2**30:.1f} GiB of memory"
        if info.get("memory_available"):
            memory += f" ({info['memory_available'] / 2**30:.1f} GiB available)"
        parts.append(memory)
    parts += [info["system"], f"Python {info['python']}", f"numpy {info['numpy']}"]
    if info.get("rclpy"):
        parts.append(f"rclpy {info['rclpy']}" + (f" ({info['rmw']})" if info.get("rmw") else ""))
    return ", ".join(parts)
