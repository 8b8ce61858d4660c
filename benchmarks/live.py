"""
What the live view costs the loop, for ``python -m benchmarks bench --section live``.

Lockstep: :func:`~vessel_control.runner.engine.run_scenario` on the ellipse without the
live view, with it (``vessel_control run --live``: the marker node and the bridge on
their own thread) and with it and a Foxglove client subscribed to every channel the
bridge advertises (the markers, ``/odom``, every topic of the run) or to those the
package's Foxglove layout shows, the four interleaved over the repeats; steps per wall
second and the process's CPU time per step (set-up included, less sensitive to other
processes' load), medians of the repeats. The client is a process of its own, as the
Foxglove app is.

Realtime: the latency of :func:`~benchmarks.realtime.realtime_latency` (the three nodes
as processes), without and with the live view's two executables as processes beside them
and a client of the layout's topics connected.
"""

import asyncio
import json
import os
import select
import socket
import statistics
import subprocess
import sys
import threading
import time

from benchmarks.dds import CONFIG, scratch_directory

__all__ = ["FoxgloveClient", "KINDS", "LAYOUT", "free_port", "layout_topics", "live_cost"]

#: The Foxglove WebSocket protocol's subprotocols.
_SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
#: The kinds of lockstep run, in the order they are interleaved: without the live view,
#: with it and no client, a client of the package's Foxglove layout, a client of every topic.
KINDS = ("without", "live", "live_layout", "live_client")
#: How long (s) the live view's processes and the client get to start before measuring.
_LIVE_STARTUP = 5.0
#: The package's Foxglove layout (views/).
LAYOUT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "views",
                      "foxglove_layout.json")


def layout_topics(path=LAYOUT):
    """Return the topics the Foxglove layout at ``path`` shows: its panels' and plots'."""
    with open(path, encoding="utf-8") as stream:
        panels = json.load(stream)["configById"].values()
    topics = set()
    for panel in panels:
        topics |= set(panel.get("topics", {}))
        topics |= {path["value"].split(".")[0] for path in panel.get("paths", ())}
        if "topicToRender" in panel:
            topics.add(panel["topicToRender"])
    return sorted(topics)


def free_port():
    """Return a TCP port of 127.0.0.1 free now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class FoxgloveClient:
    """
    A Foxglove app stand-in in a process of its own: subscribes to channels, counts.

    It connects to ``ws://127.0.0.1:port`` as soon as the server listens (trying every
    50 ms) and keeps every channel advertised of ``topics`` (all by default) subscribed,
    until :meth:`close` or ``seconds`` have passed. A process, as the app is: its own
    decoding of the frames takes nothing from the measured process.
    """

    def __init__(self, port, seconds=600.0, topics=None):
        self.port, self.seconds = port, seconds
        self.messages, self.channels, self.errors = 0, {}, []
        self._process = subprocess.Popen(
            [sys.executable, "-c", f"from benchmarks.live import _client_main; "
                                   f"_client_main({int(port)}, {float(seconds)}, "
                                   f"{None if topics is None else list(topics)!r})"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
            cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

    def wait_ready(self, timeout=120.0):
        """
        Wait until the client process has imported what it needs and is trying to connect.

        Its start-up (a Python process importing websockets) takes seconds on a loaded
        machine, longer than a short lockstep run: without the wait it could connect
        after the run's server had gone. Return whether it said it was ready in time.
        """
        ready, _, _ = select.select([self._process.stdout], [], [], timeout)
        return bool(ready) and self._process.stdout.readline().strip() == "ready"

    def close(self):
        """Stop the client; return the messages it received (and keep its channels)."""
        try:
            out, _ = self._process.communicate("stop\n", timeout=30.0)
            report = json.loads(out.strip().splitlines()[-1])
        except (subprocess.TimeoutExpired, ValueError, IndexError) as exc:
            self._process.kill()
            self.errors.append(f"the client gave no report: {exc}")
            return self.messages
        self.messages, self.errors = report["messages"], report["errors"]
        self.channels = {int(key): topic for key, topic in report["channels"].items()}
        return self.messages


async def _session(port, seconds, state, done, topics):
    import websockets

    deadline = time.monotonic() + seconds
    while not done.is_set() and time.monotonic() < deadline:
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=_SUBPROTOCOLS)
            break
        except OSError:
            await asyncio.sleep(0.05)
    else:
        return
    async with ws:
        while not done.is_set() and time.monotonic() < deadline:
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=0.2)
            except asyncio.TimeoutError:
                continue
            except websockets.ConnectionClosed:
                return                         # the run ended: its server stopped
            if isinstance(frame, bytes):
                state["messages"] += 1
                continue
            message = json.loads(frame)
            if message["op"] == "advertise":
                new = [c for c in message["channels"] if c["id"] not in state["channels"]
                       and (topics is None or c["topic"] in topics)]
                state["channels"].update({c["id"]: c["topic"] for c in new})
                if new:
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": c["id"], "channelId": c["id"]} for c in new]}))


def _client_main(port, seconds, topics=None):
    """Run the client until a line on stdin; print its report as JSON."""
    state = {"messages": 0, "channels": {}, "errors": []}
    done = threading.Event()

    def wait_for_stop():
        sys.stdin.readline()
        done.set()
    threading.Thread(target=wait_for_stop, daemon=True).start()
    try:
        import websockets  # noqa: F401  (imported before saying ready: it is the slow part)
        print("ready", flush=True)
        asyncio.run(_session(port, seconds, state, done, topics))
    except Exception as exc:                   # reported with the figures
        state["errors"].append(f"{type(exc).__name__}: {exc}")
    done.wait(timeout=seconds)
    print(json.dumps(state), flush=True)


def _lockstep(duration, repeats, say):
    from vessel_control.runner.engine import run_scenario

    runs = {kind: [] for kind in KINDS}
    clients = []
    for repeat in range(repeats):
        for kind in KINDS:
            port = None if kind == "without" else free_port()
            client = FoxgloveClient(port) if kind == "live_client" else \
                FoxgloveClient(port, topics=layout_topics()) if kind == "live_layout" else None
            if client is not None and not client.wait_ready():
                clients.append("a client process did not start within 120 s")
            cpu = time.process_time()
            info = run_scenario(CONFIG, duration=duration, live=port).info
            cpu = time.process_time() - cpu
            row = {"cpu_per_step_ms": 1e3 * cpu / info["steps"],
                   "steps_per_s": info["steps"] / info["wall_time"],
                   "real_time_factor": info["real_time_factor"], "wall_s": info["wall_time"]}
            if client is not None:
                row["client_messages"] = client.close()
                row["client_channels"] = len(client.channels)
                clients += client.errors
            if port is not None:
                row.update(info["live"])
                row["busy_share"] = row["busy_s"] / info["wall_time"]
            runs[kind].append(row)
            if say:
                say(f"      {kind}: {row['steps_per_s']:.0f} steps/s (repeat {repeat + 1} of "
                    f"{repeats})")
    figures = {kind: {"runs": rows,
                      "steps_per_s": statistics.median(r["steps_per_s"] for r in rows),
                      "cpu_per_step_ms": statistics.median(r["cpu_per_step_ms"] for r in rows),
                      "real_time_factor": statistics.median(r["real_time_factor"]
                                                            for r in rows)}
               for kind, rows in runs.items()}
    for kind in KINDS[1:]:
        figures[kind]["relative"] = figures[kind]["steps_per_s"] / \
            figures["without"]["steps_per_s"]
        # The process's CPU time per step (set-up included): what the rate would be
        # where the loop had a core to itself, and the live view's work took turns with it.
        figures[kind]["cpu_relative"] = figures["without"]["cpu_per_step_ms"] / \
            figures[kind]["cpu_per_step_ms"]
    figures["client_errors"] = clients
    return figures


def _start_live(loop, port):
    """Start the live view's executables beside the loop's processes, and a layout's client."""
    loop.start("vessel_markers", with_file=False)
    loop.start("live_bridge", extra=(f"port:={port}",), with_file=False)
    client = FoxgloveClient(port, topics=layout_topics())
    # Their start-up (a Python process each, the client's connection) before the warm-up:
    # the measured window sees them running, not starting.
    loop.spin_for(_LIVE_STARTUP)
    return client


def _realtime(duration, say):
    from benchmarks.realtime import realtime_latency

    without = realtime_latency(duration=duration, say=say)
    port, client = free_port(), []

    def start(loop):
        client.append(_start_live(loop, port))
    with_live = realtime_latency(duration=duration, say=say, extra=start)
    received = client[0].close() if client else 0
    return {"without": without, "live_client": with_live, "client_messages": received,
            "client_channels": len(client[0].channels) if client else 0,
            "client_errors": client[0].errors if client else []}


def live_cost(duration=30.0, repeats=3, realtime_duration=20.0, say=None):
    """
    Measure the lockstep rate and the realtime latency without and with the live view.

    Returns
    -------
    dict
        ``lockstep``: per kind (:data:`KINDS`) the runs and the
        medians ``steps_per_s``, ``real_time_factor`` and, for the live kinds,
        ``relative`` (steps per second over those without); ``realtime``: the figures of
        :func:`~benchmarks.realtime.realtime_latency` ``without`` and ``live_client`` (with
        the live view and a client of the layout's topics);
        the load average before and after; ``duration_s``, ``repeats``.

    """
    load_before = list(os.getloadavg())
    with scratch_directory():
        lockstep = _lockstep(duration, repeats, say)
    realtime = _realtime(realtime_duration, say)
    return {"duration_s": duration, "repeats": repeats, "realtime_duration_s": realtime_duration,
            "lockstep": lockstep, "realtime": realtime, "load_before": load_before,
            "load_after": list(os.getloadavg())}
