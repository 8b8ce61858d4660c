"""
What the live view costs the loop, for ``python -m benchmarks bench --section live``.

Lockstep: :func:`~vessel_control.runner.engine.run_scenario` on the ellipse without the
live view, with it (``vessel_control run --live``: the marker node and the bridge on
their own thread) and with it and a Foxglove client subscribed to every channel the
bridge advertises (the markers, ``/odom``, every topic of the run), the three
interleaved over the repeats; steps per wall second, median of the repeats.

Realtime: the latency of :func:`~benchmarks.realtime.realtime_latency` (the three nodes
as processes), without and with the live view's two executables as processes beside them
and the same client connected.
"""

import asyncio
import json
import os
import socket
import statistics
import threading
import time

from benchmarks.dds import CONFIG, scratch_directory

__all__ = ["FoxgloveClient", "free_port", "live_cost"]

#: The Foxglove WebSocket protocol's subprotocols.
_SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
#: The kinds of lockstep run, in the order they are interleaved.
KINDS = ("without", "live", "live_client")


def free_port():
    """Return a TCP port of 127.0.0.1 free now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class FoxgloveClient:
    """
    A Foxglove app stand-in on a thread: subscribes to every channel, counts the messages.

    It connects to ``ws://127.0.0.1:port`` as soon as the server listens (trying every
    50 ms), until :meth:`close` or ``seconds`` have passed.
    """

    def __init__(self, port, seconds=600.0):
        self.port, self.seconds = port, seconds
        self.messages, self.channels, self.errors = 0, {}, []
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._run, name="foxglove client", daemon=True)
        self._thread.start()

    def _run(self):
        try:
            asyncio.run(self._session())
        except Exception as exc:                   # reported with the figures
            self.errors.append(f"{type(exc).__name__}: {exc}")

    async def _session(self):
        import websockets

        deadline = time.monotonic() + self.seconds
        while not self._done.is_set() and time.monotonic() < deadline:
            try:
                ws = await websockets.connect(f"ws://127.0.0.1:{self.port}",
                                              subprotocols=_SUBPROTOCOLS)
                break
            except OSError:
                await asyncio.sleep(0.05)
        else:
            return
        async with ws:
            while not self._done.is_set() and time.monotonic() < deadline:
                try:
                    frame = await asyncio.wait_for(ws.recv(), timeout=0.2)
                except asyncio.TimeoutError:
                    continue
                except websockets.ConnectionClosed:
                    return                         # the run ended: its server stopped
                if isinstance(frame, bytes):
                    self.messages += 1
                    continue
                message = json.loads(frame)
                if message["op"] == "advertise":
                    new = [c for c in message["channels"] if c["id"] not in self.channels]
                    self.channels.update({c["id"]: c["topic"] for c in new})
                    if new:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": c["id"], "channelId": c["id"]} for c in new]}))

    def close(self):
        """Stop the client; return the messages it received."""
        self._done.set()
        self._thread.join(timeout=5.0)
        return self.messages


def _lockstep(duration, repeats, say):
    from vessel_control.runner.engine import run_scenario

    runs = {kind: [] for kind in KINDS}
    clients = []
    for repeat in range(repeats):
        for kind in KINDS:
            port = None if kind == "without" else free_port()
            client = FoxgloveClient(port) if kind == "live_client" else None
            info = run_scenario(CONFIG, duration=duration, live=port).info
            row = {"steps_per_s": info["steps"] / info["wall_time"],
                   "real_time_factor": info["real_time_factor"]}
            if client is not None:
                row["client_messages"] = client.close()
                row["client_channels"] = len(client.channels)
                clients += client.errors
            if port is not None:
                row.update(info["live"])
            runs[kind].append(row)
            if say:
                say(f"      {kind}: {row['steps_per_s']:.0f} steps/s (repeat {repeat + 1} of "
                    f"{repeats})")
    figures = {kind: {"runs": rows,
                      "steps_per_s": statistics.median(r["steps_per_s"] for r in rows),
                      "real_time_factor": statistics.median(r["real_time_factor"]
                                                            for r in rows)}
               for kind, rows in runs.items()}
    for kind in KINDS[1:]:
        figures[kind]["relative"] = figures[kind]["steps_per_s"] / \
            figures["without"]["steps_per_s"]
    figures["client_errors"] = clients
    return figures


def _start_live(loop, port):
    """Start the live view's executables beside the loop's processes, and a client."""
    loop.start("vessel_markers", with_file=False)
    loop.start("live_bridge", extra=(f"port:={port}",), with_file=False)
    return FoxgloveClient(port)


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
        ``lockstep``: per kind (``without``, ``live``, ``live_client``) the runs and the
        medians ``steps_per_s``, ``real_time_factor`` and, for the live kinds,
        ``relative`` (steps per second over those without); ``realtime``: the figures of
        :func:`~benchmarks.realtime.realtime_latency` ``without`` and ``live_client``;
        the load average before and after; ``duration_s``, ``repeats``.

    """
    load_before = list(os.getloadavg())
    with scratch_directory():
        lockstep = _lockstep(duration, repeats, say)
    realtime = _realtime(realtime_duration, say)
    return {"duration_s": duration, "repeats": repeats, "realtime_duration_s": realtime_duration,
            "lockstep": lockstep, "realtime": realtime, "load_before": load_before,
            "load_after": list(os.getloadavg())}
