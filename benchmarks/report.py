"""
The Markdown report of a benchmark run, from the blocks of ``report_template.md``.

The text is in the template; this module chooses the blocks and computes the figures
they show. A section whose measurement failed or found no samples says
``not measured: <reason>`` under its heading, and a single figure without samples
prints ``not measured``: never ``nan``.
"""

import importlib.resources
import math
import re
import statistics

__all__ = ["DDS_SECTIONS", "LOCKSTEP_BAG_TARGET", "LOCKSTEP_TARGET", "NOT_MEASURED",
           "ReportTemplate", "SECTIONS", "benchmark_table",
           "missing_sections", "section_reason"]

#: The sections of a run: (key in the results, heading block), in the report's order.
SECTIONS = (("control_step", "h_step"), ("offline", "h_offline"),
            ("lockstep", "h_lockstep"), ("breakdown", "h_breakdown"),
            ("messages", "h_messages"), ("realtime", "h_realtime"), ("floor", None),
            ("memory", "h_memory"), ("memory_traced", None), ("fleet", "h_fleet"),
            ("live", "h_live"))
#: Sections that need rclpy.
DDS_SECTIONS = ("lockstep", "breakdown", "messages", "realtime", "floor", "memory",
                "memory_traced", "fleet", "live")

_BLOCK = re.compile(r"^<!-- (\w+) -->$", re.MULTILINE)


class _NotMeasured:
    """A figure without samples: formats as "not measured" whatever the format."""

    def __format__(self, spec):
        return "not measured"

    def __str__(self):
        return "not measured"


NOT_MEASURED = _NotMeasured()


def _missing(value):
    return value is None or (isinstance(value, float) and math.isnan(value))


def _figures(value):
    """Return ``value`` with None and nan, also inside dicts, replaced by NOT_MEASURED."""
    if isinstance(value, dict):
        return {key: _figures(item) for key, item in value.items()}
    return NOT_MEASURED if _missing(value) else value


class ReportTemplate:
    """
    The named blocks of a report template.

    Parameters
    ----------
    text : str, optional
        The template; by default ``report_template.md`` next to this module.

    """

    def __init__(self, text=None):
        """Split ``text`` into its blocks."""
        if text is None:
            text = importlib.resources.files(__package__).joinpath(
                "report_template.md").read_text(encoding="utf-8")
        pieces = _BLOCK.split(text)
        self.blocks = {name: body.strip("\n") for name, body in zip(pieces[1::2], pieces[2::2])}

    def fill(self, block, /, **fields):
        """Return ``block`` filled with ``fields`` (None and nan: "not measured")."""
        return self.blocks[block].format_map(_figures(fields))


def _verdict(ok):
    return "**met**" if ok else "**missed**"


def _mib(value):
    return NOT_MEASURED if _missing(value) else f"{value / 2**20:.0f} MiB"


def _kib(value):
    return NOT_MEASURED if _missing(value) else f"{value / 1024:.2f} KiB"


def section_reason(results, key, template):
    """Return why section ``key`` of ``results`` has no figures, or None if it has them."""
    if key not in results:
        if key in DDS_SECTIONS and not results.get("machine_info", {}).get("rclpy"):
            return template.fill("not_installed")
        return "not run"
    value = results[key]
    if isinstance(value, dict) and "not_measured" in value:
        return value["not_measured"]
    if key == "realtime" and not value["odometries_answered"]:
        return template.fill("unanswered", **value)
    return None


def _run_sections(results):
    """Return the sections ``results`` was asked to run (all, without ``sections``)."""
    asked = results.get("sections")
    if asked is None:
        return [key for key, _ in SECTIONS]
    asked = set(asked) | ({"memory_traced"} if "memory" in asked else set()) | \
        ({"floor"} if "realtime" in asked else set())
    return [key for key, _ in SECTIONS if key in asked]


def missing_sections(results, template=None):
    """Return ``(key, reason)`` of each section asked of ``results`` that measured nothing."""
    template = template or ReportTemplate()
    found = [(key, section_reason(results, key, template)) for key in _run_sections(results)]
    bag = results.get("lockstep_bag")
    if isinstance(bag, dict) and "not_measured" in bag:
        found.append(("lockstep_bag", bag["not_measured"]))
    return [(key, reason) for key, reason in found if reason is not None]


def _step(t, results, measured):
    step = results["control_step"]
    rows = [t.fill("step_row", name=name, **figures) for name, figures in step["variants"].items()]
    return [t.fill("step", rows="\n".join(rows), timer_cost_ns=step["timer_cost_ns"])]


def _offline(t, results, measured):
    offline = results["offline"]
    i40 = offline["I40_relative_difference"]
    if _missing(i40):
        i40 = t.fill("i40_short", **offline) if offline["duration_s"] < 40.0 else NOT_MEASURED
    else:
        i40 = f"{i40:.1e}"
    return [t.fill("offline", **dict(offline, I40_relative_difference=i40))]


def _per_executor(figures):
    """Return ``[(executor, figures)]``: each executor's figures, or the one run's."""
    if isinstance(figures, dict) and figures.get("executors"):
        return list(figures["executors"].items())
    return [(figures.get("executor", "single"), figures)]


#: The lockstep targets (real-time factor) without a bag and recording one.
LOCKSTEP_TARGET, LOCKSTEP_BAG_TARGET = 30.0, 25.0


def _share(figures):
    share = figures.get("share_of_floor")
    return "" if _missing(share) else f"{100 * share:.0f} %"


def _lockstep(t, results, measured):
    loop = results["lockstep"]
    rows = [t.fill("lockstep_row", repeats=len(figures["runs"]), executor=kind,
                   duration_s=loop["duration_s"], share=_share(figures),
                   verdict=_verdict(figures["real_time_factor"] >= LOCKSTEP_TARGET), **{
                       key: value for key, value in figures.items() if key != "duration_s"})
            for kind, figures in _per_executor(loop)]
    bag = results.get("lockstep_bag")
    if isinstance(bag, dict) and "not_measured" in bag:
        rows.append(t.fill("lockstep_bag_missing_row", reason=bag["not_measured"]))
    elif bag:
        rows += [t.fill("lockstep_bag_row", executor=kind, share=_share(figures),
                        verdict=_verdict(figures["real_time_factor"] >= LOCKSTEP_BAG_TARGET),
                        **figures)
                 for kind, figures in _per_executor(bag)]
    rows += [t.fill("floor_row", executor=kind, floor=figures["floor_steps_per_s"],
                    floor_factor=figures["floor_steps_per_s"] / loop["rate_hz"])
             for kind, figures in _per_executor(loop)
             if not _missing(figures.get("floor_steps_per_s"))]
    if "messages" in measured:
        messages = results["messages"]
        ping = messages.get("ping_pong_by_executor") or \
            {"single": messages["ping_pong_steps_per_s"]}
        rows += [t.fill("ping_row", executor=kind, ping=value,
                        ping_factor=value / loop["rate_hz"]) for kind, value in ping.items()]
    parts = [t.fill("lockstep", rows="\n".join(rows), target=LOCKSTEP_TARGET,
                    bag_target=LOCKSTEP_BAG_TARGET)]
    # (a few more than the steps: the initial sample, and its start-up repeats)
    for _, figures in (_per_executor(bag) if isinstance(bag, dict) and "not_measured" not in bag
                       else []):
        if figures.get("bag_odometries") and figures["bag_odometries"] > figures["steps"] + 10:
            parts.append(t.fill("bag_drain", **figures))
            break
    return parts


def _breakdown(t, results, measured):
    cut = results["breakdown"]
    step_us = cut["step_us"]

    def share(value):
        return t.fill("share", us=value, percent=100 * value / step_us)
    callback_rows = [t.fill("callback_row", **row) for row in cut["callbacks"]
                     if row["us_per_step"] >= 1.0]
    publish_rows = [t.fill("publish_row", **row) for row in cut["publishes"]
                    if row["us_per_step"] >= 1.0]
    if cut.get("waits_timed", True):
        executor_rows = t.fill("executor_rows_timed",
                               executor_python=share(cut["executor_python_us_per_step"]),
                               wait=share(cut["wait_us_per_step"]), **cut)
    else:
        executor_rows = t.fill("executor_rows_events",
                               executor_all=share(cut["executor_us_per_step"]), **cut)
    parts = [t.fill("breakdown", executor_rows=executor_rows,
                    publish=share(cut["publish_us_per_step"]),
                    callback=share(cut["callback_us_per_step"]),
                    callback_rows="\n".join(callback_rows),
                    publish_rows="\n".join(publish_rows),
                    **dict({"executor": "single"}, **cut))]
    if "lockstep" in measured:
        # What a loop exchanging only odometry and the command would cost, by the same figures.
        cb = {(row["node"], row["topic"]): row["us_per_call"] for row in cut["callbacks"]}
        pub = {row["topic"]: row["us_per_call"] for row in cut["publishes"]}
        essential = (2 * cut["executor_us_per_callback"] + pub.get("/odom", 0.0)
                     + pub.get("/cmd_wrench", 0.0) + cb.get(("adaptive_controller", "odom"), 0.0)
                     + cb.get(("plant_simulator", "cmd_wrench"), 0.0))
        parts.append(t.fill("essential", essential_us=essential, steps_per_s=1e6 / essential,
                            factor=1e6 / essential / results["lockstep"]["rate_hz"]))
    return parts


def _messages(t, results, measured):
    messages = results["messages"]
    idle = messages["idle_entities_us"]
    per_spin = {f"{kind}_empty": value for kind, value in idle["empty_spin_us_per_entity"].items()}
    rows = [t.fill("message_row", name=name, us=value)
            for name, value in messages["us_per_message"].items()]
    return [t.fill("messages", rows="\n".join(rows), **idle, **per_spin)]


def _after_messages(t, results, measured):
    """Return the paragraphs after section 3's tables: entities, and why the target is missed."""
    parts = []
    entities = results["breakdown"].get("entities", {}).values() \
        if "breakdown" in measured else ()
    if entities:
        parts.append(t.fill("entities",
                            waitables=sum(counts["waitables"] for counts in entities),
                            subscriptions=sum(counts["subscriptions"] for counts in entities)))
    if {"lockstep", "breakdown", "messages"} <= measured:
        loop = results["lockstep"]
        messages = results["messages"]
        kind = loop.get("executor", "single")
        ping = (messages.get("ping_pong_by_executor") or {}).get(
            kind, messages["ping_pong_steps_per_s"])
        rate = loop["rate_hz"]
        step_us = 1e6 / loop["steps_per_s"]
        if loop["real_time_factor"] < LOCKSTEP_TARGET:
            budget = 1e6 / (LOCKSTEP_TARGET * rate)
            parts.append(t.fill("lockstep_missed", executor=kind, step_us=step_us,
                                target=LOCKSTEP_TARGET,
                                factor=loop["real_time_factor"], ping=ping,
                                ping_factor=ping / rate, budget_us=budget, ping_us=1e6 / ping,
                                left_us=budget - 1e6 / ping))
        bag = results.get("lockstep_bag")
        if isinstance(bag, dict) and "not_measured" not in bag and \
                bag["real_time_factor"] < LOCKSTEP_BAG_TARGET:
            bag_step_us = 1e6 / bag["steps_per_s"]
            parts.append(t.fill("lockstep_bag_missed", executor=bag.get("executor", kind),
                                bag_factor=bag["real_time_factor"],
                                factor=loop["real_time_factor"],
                                bag_us=bag_step_us - step_us,
                                bag_per_step=bag["bag_messages"] / max(bag["steps"], 1)))
    return parts


def _realtime(t, results, measured):
    realtime = results["realtime"]
    names = {"latency": "latency_ms", "wait": "odom_to_control_step_ms",
             "out": "control_step_to_receipt_ms", "transport": "odom_transport_ms",
             "jitter": "control_period_jitter_ms", "plant": "plant_period_jitter_ms"}
    rows = {short: realtime[key] for short, key in names.items()}
    lat_p99, jitter_p99 = rows["latency"]["p99"], rows["jitter"]["p99"]
    skipped = (" " + t.fill("skipped_periods")
               if realtime["odometries"] < 0.98 * realtime["commands"] else "")
    fields = dict(realtime, **rows, skipped=skipped,
                  probe_executor=realtime.get("probe_executor", "single"),
                  latency_verdict=None if lat_p99 is None else _verdict(lat_p99 <= 2.0),
                  jitter_verdict=None if jitter_p99 is None else _verdict(jitter_p99 <= 1.0))
    parts = [t.fill("realtime", **fields)]
    if "floor" in measured:
        parts.append(_floor(t, results["floor"], rows["transport"]))
    if lat_p99 is not None and lat_p99 > 2.0:
        parts.append(t.fill("latency_missed", wait_p50=rows["wait"]["p50"],
                            out_p50=rows["out"]["p50"], out_p99=rows["out"]["p99"]))
    if jitter_p99 is not None and jitter_p99 > 1.0:
        parts.append(t.fill("jitter_missed", load_before=realtime.get("load_before", [0])[0],
                            load_after=realtime.get("load_after", [0])[0],
                            cpus=results.get("machine_info", {}).get("logical_cpus")))
    return parts


def _floor(t, floor, transport):
    """Return the transport's floor: one odometry alone, per receiving executor and profile."""
    rows = [t.fill("floor_latency_row", name=name, runs=", ".join(
        f"{value:.3f}" for value in floor[name]["run_p50_ms"]), **floor[name]["latency_ms"])
        for name in floor["order"]]
    return t.fill("floor", rows="\n".join(rows), transport=transport,
                  load_before=floor["load_before"][0], load_after=floor["load_after"][0],
                  **{key: floor[key] for key in ("count", "rate_hz")})


def _memory_cells(memory):
    return dict(memory, rss_before_run=_mib(memory["rss_before_run"]),
                peak_rss=_mib(memory["peak_rss"]), growth_per_step=_kib(memory["growth_per_step"]),
                heap_growth_per_step=_kib(memory.get("heap_growth_per_step")),
                python_heap_peak=_mib(memory.get("python_heap_peak")))


def _memory(t, results, measured):
    memory = results["memory"]
    rows = [t.fill("memory_row", **_memory_cells(memory))]
    if "memory_traced" in measured:
        rows.append(t.fill("memory_traced_row", **_memory_cells(results["memory_traced"])))
    else:
        rows.append(t.fill("memory_traced_missing_row",
                           reason=section_reason(results, "memory_traced", t)))
    ru_maxrss, peak = memory.get("ru_maxrss"), memory["peak_rss"]
    if ru_maxrss is None or abs(ru_maxrss - peak) <= 0.05 * peak:
        note = t.fill("ru_maxrss_agrees")
    else:
        note = t.fill("ru_maxrss_differs", ru_maxrss=_mib(ru_maxrss))
    return [t.fill("memory", rows="\n".join(rows), ru_maxrss=note)]


def _fleet(t, results, measured):
    fleet = results["fleet"]
    rows = [t.fill("fleet_row", **row) for row in fleet["rows"]]
    spread = [t.fill("fleet_spread_row", **row) for row in fleet.get("spread_rows", ())]
    return [t.fill("fleet", rows="\n".join(rows), spread_rows="\n".join(spread),
                   single_rtf=fleet["single"]["real_time_factor"],
                   single_wall=fleet["single"]["wall_s"], load_before=fleet["load_before"][0],
                   load_after=fleet["load_after"][0],
                   **{key: value for key, value in fleet.items()
                      if key not in ("rows", "spread_rows", "single", "load_before",
                                     "load_after")})]


def _busy(runs):
    shares = [run["busy_share"] for run in runs if "busy_share" in run]
    return f"{100 * statistics.median(shares):.1f} %" if shares else "-"


def _live(t, results, measured):
    live = results["live"]
    lockstep, realtime = live["lockstep"], live["realtime"]
    rows = [t.fill("live_row", **{"relative": 1.0, "cpu_relative": 1.0, **lockstep[kind],
                                  "kind": t.fill(f"live_{kind}").strip(),
                                  "runs": ", ".join(f"{run['steps_per_s']:.0f}"
                                                    for run in lockstep[kind]["runs"]),
                                  "busy": _busy(lockstep[kind]["runs"])})
            for kind in ("without", "live", "live_layout", "live_client") if kind in lockstep]
    without, watched = realtime["without"]["latency_ms"], realtime["live_client"]["latency_ms"]
    worst = min(lockstep[kind]["relative"] for kind in ("live", "live_layout", "live_client")
                if kind in lockstep)
    p99 = None if None in (without["p99"], watched["p99"]) else watched["p99"] - without["p99"]
    return [t.fill("live", rows="\n".join(rows), without=without, watched=watched,
                   p99_change=p99, lockstep_verdict=_verdict(worst >= 0.9),
                   realtime_verdict=None if p99 is None else _verdict(p99 <= 0.5),
                   load_before=live["load_before"][0], load_after=live["load_after"][0],
                   client_messages=realtime["client_messages"],
                   **{key: value for key, value in live.items()
                      if key in ("duration_s", "repeats", "realtime_duration_s")})]


#: Heading block -> what renders the section's body, given the measured sections.
_BODIES = {"h_step": _step, "h_offline": _offline, "h_lockstep": _lockstep,
           "h_breakdown": _breakdown, "h_messages": _messages, "h_realtime": _realtime,
           "h_memory": _memory, "h_fleet": _fleet, "h_live": _live}


def benchmark_table(results, template=None):
    """
    Return the Markdown report of ``results`` (what ``python -m benchmarks bench`` measured).

    Parameters
    ----------
    results : dict
        The figures of a run, as written by ``--json``.
    template : ReportTemplate, optional
        The text; by default ``report_template.md``.

    Returns
    -------
    str
        The report, blocks separated by a blank line, ending with a newline.

    """
    t = template or ReportTemplate()
    load = results.get("load_average") or [None] * 3
    parts = [t.fill("header", date=results["date"], machine=results["machine"],
                    load1=load[0], load5=load[1], load15=load[2])]
    if results.get("quick"):
        parts.append(t.fill("quick_note"))
    reasons = {key: section_reason(results, key, t) for key, _ in SECTIONS}
    measured = {key for key, reason in reasons.items() if reason is None}
    asked = _run_sections(results)
    for key, heading in SECTIONS:
        if heading is None or key not in asked:
            continue
        parts.append(t.fill(heading))
        if key in measured:
            parts += _BODIES[heading](t, results, measured)
        else:
            parts.append(t.fill("not_measured", reason=reasons[key]))
        if heading == "h_messages":
            parts += _after_messages(t, results, measured)
    parts.append(t.fill("footer", minutes=results["bench_wall_s"] / 60))
    return "\n\n".join(parts) + "\n"
