"""
The three nodes as processes in a ROS domain of their own, with nodes of this process among them.

The harness of the measurements that need the deployed form of the loop: the realtime
latency (:mod:`~benchmarks.realtime`), the three-process cases of
:mod:`~benchmarks.stress` and the killed nodes of :mod:`~benchmarks.faults`
(and ``test/system/test_fault_nodes.py``, which runs the same functions).
"""

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

from benchmarks.dds import CONFIG, environment
from vessel_control.runner.domains import claim_domain

__all__ = ["BENCH_DOMAINS", "NODES", "NodeProcesses", "REALTIME", "claim_bench_domain",
           "node_command"]

#: The node executables, each also ``vessel_control.nodes.<name>:main``.
NODES = ("plant_simulator", "trajectory_generator", "adaptive_controller")
#: Each node's ``-p`` arguments in realtime mode on the system clock; the controller
#: configures and activates itself, as under the launch files.
REALTIME = {"plant_simulator": ("mode:=realtime", "use_sim_time:=false"),
            "trajectory_generator": ("use_sim_time:=false",),
            "adaptive_controller": ("mode:=realtime", "use_sim_time:=false",
                                    "start_state:=active")}
#: How long a stopped node may take to end after SIGINT before it is killed (s).
_STOP_TIMEOUT = 10.0


#: The ROS domain ids the benchmarks' processes claim: the tests and the fleets spread over
#: processes claim theirs from 10..101 (vessel_control.runner.domains).
BENCH_DOMAINS = range(1, 10)


def claim_bench_domain():
    """
    Claim a domain id of :data:`BENCH_DOMAINS` that no other run on this machine holds.

    Returns a :class:`~vessel_control.runner.domains.DomainClaim` (lock files, as the
    package's runs claim theirs): two benchmarks started at once, say in two clones'
    test suites, never share a domain (an id from the pid alone once gave both 1 in 9).
    """
    return claim_domain(BENCH_DOMAINS)


def node_command(executable, extra, config=CONFIG, remaps=()):
    """
    Return the command line of one node.

    Parameters
    ----------
    executable : str
        One of :data:`NODES`: its console script where installed, else its ``main`` run
        by this Python.
    extra : sequence of str
        ``name:=value`` items, each given with ``-p``.
    config : str or None
        The parameters file (a packaged name or a path); None for none.
    remaps : sequence of str
        ``from:=to`` rules, each given with ``-r``.

    Returns
    -------
    list of str

    """
    from vessel_control.params.files import resolve_config
    found = shutil.which(executable, path=os.path.dirname(sys.executable)) \
        or shutil.which(executable)
    command = [found] if found else [
        sys.executable, "-c", f"import sys; from vessel_control.nodes.{executable} import main; "
                              f"sys.exit(main())"]
    given = [] if config is None else ["--params-file", resolve_config(config)]
    return command + ["--ros-args", *given] + \
        [item for pair in extra for item in ("-p", pair)] + \
        [item for remap in remaps for item in ("-r", remap)]


class NodeProcesses:
    """
    The nodes as processes in a ROS domain of their own, and this process's nodes among them.

    Parameters
    ----------
    domain : int, optional
        The ROS domain of the processes and of this process's context (discovery on this
        host only); one claimed by :func:`claim_bench_domain` by default, released by
        :meth:`close`.
    config : str
        The parameters file every node starts on.
    arguments : dict, optional
        The ``-p`` items of each executable (:data:`REALTIME` by default); :meth:`start`
        adds to them.
    executor : {"single", "events"}
        What this process's nodes spin on (:func:`~vessel_control.nodes.executors.make_executor`).

    Notes
    -----
    Used as a context manager, or closed with :meth:`close`: the processes are stopped
    (SIGINT, then killed), this process's nodes destroyed and its context shut down.
    What each node prints, over all its starts, is kept until then (:meth:`log`).

    """

    def __init__(self, domain=None, config=CONFIG, arguments=None, executor="single"):
        import rclpy
        from rclpy.context import Context

        from vessel_control.nodes.executors import make_executor

        self._rclpy = rclpy
        self._claim = claim_bench_domain() if domain is None else None
        self.domain = self._claim.domain if domain is None else int(domain)
        self.config = config
        self.arguments = REALTIME if arguments is None else arguments
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain),
                        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
        self.processes, self.nodes = {}, []
        self._logs = tempfile.mkdtemp(prefix="vessel_control-nodes-")
        self._log_files = {}
        self.context = Context()
        with environment(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=self.domain):
            rclpy.init(context=self.context, domain_id=self.domain)
        self.executor, self.executor_kind = make_executor(executor, self.context)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def add(self, node):
        """Spin ``node`` (built with :attr:`context`) here; return it."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    # --- processes --------------------------------------------------------------------
    def start(self, name, extra=(), remaps=(), with_file=True):
        """
        Start the node ``name``, with ``-p`` ``extra`` and ``-r`` ``remaps`` items.

        ``with_file=False`` gives it no parameters file (a node that the file has no
        section for refuses it).

        Returns
        -------
        int
            The system clock (ns) just before.

        """
        log = self._log_files.get(name)
        if log is None:
            log = self._log_files[name] = open(os.path.join(self._logs, f"{name}.log"), "a",
                                               encoding="utf-8")
        started = time.time_ns()
        self.processes[name] = subprocess.Popen(
            node_command(name, [*self.arguments.get(name, ()), *extra],
                         self.config if with_file else None, remaps),
            env=self.env, stdout=log, stderr=subprocess.STDOUT)
        return started

    def kill(self, name):
        """SIGKILL the node ``name``; return the system clock (ns) just before."""
        process = self.processes.pop(name)
        killed = time.time_ns()
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=30)
        return killed

    def log(self, name):
        """Return everything the node ``name`` printed, over all its starts."""
        if name in self._log_files:
            self._log_files[name].flush()
        path = os.path.join(self._logs, f"{name}.log")
        if not os.path.exists(path):
            return ""
        with open(path, encoding="utf-8") as stream:
            return stream.read()

    def logs(self, names=None, tail=2000):
        """Return the last ``tail`` characters each of ``names`` (all started) printed."""
        return "\n".join(f"--- {name}\n{self.log(name)[-tail:]}"
                         for name in (self._log_files if names is None else names))

    def died(self):
        """Return the names of the nodes that exited by themselves."""
        return [name for name, p in self.processes.items() if p.poll() is not None]

    def close(self):
        """Stop every process (SIGINT, then SIGKILL), this process's nodes and its context."""
        for process in self.processes.values():
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        deadline = time.monotonic() + _STOP_TIMEOUT
        for process in self.processes.values():
            try:
                process.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        for log in self._log_files.values():
            log.close()
        shutil.rmtree(self._logs, ignore_errors=True)
        self.executor.shutdown()
        for node in self.nodes:
            node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)
        if self._claim is not None:
            self._claim.release()

    # --- spinning ---------------------------------------------------------------------
    def spin_until(self, predicate, timeout):
        """
        Spin until ``predicate()`` holds; return its value (None when time is up).

        Raises
        ------
        RuntimeError
            A node exited by itself meanwhile; with what it printed.

        """
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            # Predicates that scan what was recorded are looked at every 50 ms, not after
            # each message, or the spinning falls behind a busy loop and queues overflow.
            look = time.monotonic() + 0.05
            while time.monotonic() < look:
                self.executor.spin_once(timeout_sec=0.01)
            value = predicate()
            if value:
                return value
            dead = self.died()
            if dead:
                raise RuntimeError(f"{', '.join(dead)} exited by itself:\n" + self.logs(dead))
        return None

    def wait_for(self, predicate, timeout, failure):
        """
        Spin until ``predicate()`` holds; return its value.

        Raises
        ------
        RuntimeError
            ``failure``, with what the nodes printed, when time is up or a node exited.

        """
        value = self.spin_until(predicate, timeout)
        if not value:
            raise RuntimeError(f"{failure}; the nodes' output:\n" + self.logs())
        return value

    def spin_for(self, seconds):
        """Spin for ``seconds`` of wall time."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)

    def spin_pending(self, rounds=20):
        """Spin ``rounds`` short rounds: what the nodes sent last arrives."""
        for _ in range(rounds):
            self.executor.spin_once(timeout_sec=0.01)
