"""What a bag holds, in words: what ``ros2 bag info`` shows (storage, files, duration, start and
end as UTC and as seconds, topics with type, count and rate) plus the configuration recorded in
its ``roller_twin`` metadata record (:mod:`.metadata`), for ``roller-twin info``.

:func:`summarize` reads every message of the bag once (one pass, chunk by chunk: the counts,
first/last log times and rates are the data's, and damage — truncated or corrupt chunks,
missing files — is found as ``replay`` finds it, in :attr:`BagSummary.problems`); a time range
(:mod:`.timerange`) restricts the counts to the messages logged in it. :func:`describe` turns a
summary into text. Pure (no ROS).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ..utc import NS, format_utc
from .metadata import BagMetadata, read_bag_metadata
from .reader import BagReader
from .timerange import TimeRange

__all__ = ["TopicSummary", "BagSummary", "summarize", "describe", "parameters_in_words"]


@dataclass
class TopicSummary:
    name: str
    msgtype: str
    count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None

    @property
    def rate(self) -> float | None:
        """Messages per second between the first and the last (None for fewer than 2)."""
        if self.count < 2 or self.first_ns is None or self.last_ns <= self.first_ns:
            return None
        return (self.count - 1) * NS / (self.last_ns - self.first_ns)


@dataclass
class BagSummary:
    path: Path
    storage: str
    files: list[tuple[str, int]]                 # (name, bytes)
    topics: list[TopicSummary]
    info: dict                                   # metadata.yaml's rosbag2_bagfile_information
    metadata: BagMetadata | None
    window: tuple[int | None, int | None] | None = None
    problems: list[str] = field(default_factory=list)

    @property
    def messages(self) -> int:
        return sum(t.count for t in self.topics)

    @property
    def start_ns(self) -> int | None:
        return min((t.first_ns for t in self.topics if t.first_ns is not None), default=None)

    @property
    def end_ns(self) -> int | None:
        return max((t.last_ns for t in self.topics if t.last_ns is not None), default=None)


def summarize(path, time_range: TimeRange | None = None) -> BagSummary:
    """Read the bag once (see the module docstring); BagError (OSError) when it cannot be read."""
    reader = BagReader(path)
    window = time_range.resolve(reader.start_ns) if time_range is not None and time_range.active else None
    lo, hi = window if window is not None else (None, None)
    topics = {name: TopicSummary(name, t.msgtype) for name, t in reader.topics.items()}
    for batch in reader.batches():
        for m in batch:
            if window is not None and not TimeRange.contains(m.log_time, lo, hi):
                continue
            t = topics.get(m.topic) or topics.setdefault(m.topic, TopicSummary(m.topic, m.msgtype))
            t.count += 1
            if t.first_ns is None or m.log_time < t.first_ns:
                t.first_ns = m.log_time
            if t.last_ns is None or m.log_time > t.last_ns:
                t.last_ns = m.log_time
    files = [(f.name, f.stat().st_size) for f in reader.files if f.exists()]
    return BagSummary(Path(path), reader.storage, files, list(topics.values()), dict(reader.rosbag2_info),
                      read_bag_metadata(reader), window, list(reader.problems))


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n} B"


def _when(ns: int | None) -> str:
    return "-" if ns is None else f"{format_utc(ns, 3)}  ({ns // NS}.{ns % NS:09d} s)"


def describe(s: BagSummary, parameters: bool = False) -> str:
    """The text ``roller-twin info`` prints for one bag (``parameters``: the recorded parameter
    files in full after it)."""
    info = s.info
    files = ", ".join(f"{name} ({_size(size)})" for name, size in s.files)
    version = f", rosbag2 v{info['version']}" if info.get("version") else ""
    distro = f", ROS 2 {info['ros_distro']}" if info.get("ros_distro") else ""
    start, end = s.start_ns, s.end_ns
    lines = [f"{s.path}",
             f"  storage     {s.storage}{version}{distro}; {len(s.files)} file(s): {files}"]
    if s.window is not None:
        lines.append(f"  range       {_range_text(s.window)} (only the messages logged in it below)")
    lines += [f"  duration    {(end - start) / NS:.3f} s" if start is not None else "  duration    0 s",
              f"  start       {_when(start)}", f"  end         {_when(end)}",
              f"  messages    {s.messages} on {len(s.topics)} topic(s)"]
    width = max((len(t.name) for t in s.topics), default=0)
    twidth = max((len(t.msgtype) for t in s.topics), default=0)
    for t in s.topics:
        rate = f"{t.rate:10.3f} Hz" if t.rate is not None else "         - Hz"
        lines.append(f"    {t.name:<{width}}  {t.msgtype:<{twidth}}  {t.count:9d} msgs {rate}")
    lines += _metadata_lines(s)
    if parameters and s.metadata is not None:
        for key in ("parameters", "estimator_parameters", "input"):
            text = getattr(s.metadata, key)
            if text:
                lines += ["", f"# {key}", text.rstrip("\n")]
    return "\n".join(lines)


def _range_text(window) -> str:
    lo, hi = window
    return (f"from {format_utc(lo) if lo is not None else 'the start'} "
            f"to {format_utc(hi) if hi is not None else 'the end'}")


def _metadata_lines(s: BagSummary) -> list[str]:
    md = s.metadata
    custom = s.info.get("custom_data") or {}
    lines = [f"  custom data {', '.join(f'{k}: {v}' for k, v in custom.items())}"] if custom else []
    if md is None:
        return lines + ["  made with   unknown: no roller_twin metadata record (written by another tool or an "
                        "older roller_twin)"]
    lines.append(f"  made by     {md.made_by or 'roller_twin'} (roller_twin {md.version})")
    inp = md.input_info()
    if inp:
        lines.append(f"  input       {inp.get('path')} ({_size(int(inp.get('size') or 0))}; "
                     f"{inp.get('first_stamp') or '?'} to {inp.get('last_stamp') or '?'})"
                     + (f"; range {inp['range'].get('start') or 'start'} to {inp['range'].get('end') or 'end'}"
                        if isinstance(inp.get("range"), dict) else ""))
    try:
        nodes = md.nodes()
    except ValueError as exc:
        return lines + [f"  parameters  unreadable ({exc})"]
    if not nodes:
        lines.append("  parameters  none recorded")
    order = list(_WORDS)
    for name, values in sorted(nodes.items(), key=lambda kv: (order.index(kv[0].split("/")[-1])
                                                             if kv[0].split("/")[-1] in order else len(order), kv[0])):
        lines.append(f"  {name:<11} {parameters_in_words(name, values)}")
    if nodes:
        lines.append(f"  ({sum(len(v) for v in nodes.values())} parameters in {len(nodes)} section(s); all of "
                     "them: roller-twin info --parameters)")
    return lines


def _g(v: Mapping[str, Any], key: str, fmt: str = "g", scale: float = 1.0) -> str:
    x = v.get(key)
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return "?" if x is None else str(x)
    return format(x * scale, fmt)


def _machine(v: Mapping[str, Any]) -> str:
    if "machine.drum_mass" not in v:
        return ""
    return (f"; machine md {_g(v, 'machine.drum_mass')} kg, mf {_g(v, 'machine.frame_mass')} kg, kdf "
            f"{_g(v, 'machine.mount_stiffness', scale=1e-6)} MN/m, eta {_g(v, 'machine.mount_loss_factor')}")


def _simulator(v) -> str:
    start = v.get("clock_start") or ""
    clock = f"clock {v.get('clock', '?')}" + (f" from {start}" if start else "")
    site = "; site: a lift of {} m x {} m at {} N / {} E, {} passes per lane ({})".format(
        _g(v, "site.length"), _g(v, "site.width"), _g(v, "site.origin.latitude"), _g(v, "site.origin.longitude"),
        _g(v, "site.plan.passes_per_lane"), v.get("site.plan.pattern")) if v.get("site.enabled") else ""
    scenario = f"scenario {v['scenario']}" if v.get("scenario") else "no named scenario"
    return (f"{scenario}, model {v.get('model', '?')}, {clock}, "
            f"{_g(v, 'sample_rate')} Hz sensors (noise {_g(v, 'sensors.noise_rms')} m/s^2, range "
            f"{_g(v, 'sensors.range')} m/s^2), {_g(v, 'travel_speed')} m/s; soil {v.get('soil.law', '?')}, "
            f"profile {v.get('soil.profile.type', '?')} (ks {_g(v, 'soil.profile.ks', scale=1e-6)} MN/m, "
            f"CoV {_g(v, 'soil.profile.random.cov')}); start {_g(v, 'actuator.frequency')} Hz, "
            f"{_g(v, 'actuator.eccentric_moment')} kg*m{site}{_machine(v)}")


def _estimator(v) -> str:
    fit = _g(v, "model_fit.every")
    return (f"window {v.get('window.mode', '?')} of {_g(v, 'window.cycles')} cycle(s), {_g(v, 'harmonics')} "
            f"harmonics, frame {v.get('frame.use', '?')}, soil mass ratio {_g(v, 'soil_mass.ratio')}, pooling "
            f"to {_g(v, 'pooling.target_uncertainty', scale=100)} % over at most {_g(v, 'pooling.max_cycles')} "
            f"cycles, model fit {'off' if fit == '0' else 'every ' + fit}{_machine(v)}")


def _controller(v) -> str:
    return (f"strategy {v.get('strategy', '?')} at {_g(v, 'command_rate')} Hz, nominal "
            f"{_g(v, 'nominal.frequency')} Hz / {_g(v, 'nominal.eccentric_moment')} kg*m, envelope "
            f"{_g(v, 'envelope.frequency_min')}-{_g(v, 'envelope.frequency_max')} Hz, "
            f"{_g(v, 'envelope.eccentric_moment_min')}-{_g(v, 'envelope.eccentric_moment_max')} kg*m")


def _imu_adapter(v) -> str:
    def axis(prefix):
        return f"{'+' if v.get(prefix + '_sign', 1) > 0 else '-'}{v.get(prefix + '_axis', '?')} up"
    return (f"drum {v.get('drum_topic')} ({axis('drum')}), frame {v.get('frame_topic') or '(none)'} "
            f"({axis('frame')}), eccentric {v.get('joint_topic')} joint {v.get('joint_name') or '(first)'}, "
            f"gravity {'included' if v.get('gravity_included') else 'excluded'}, m0e0 "
            f"{_g(v, 'eccentric_moment')} kg*m, {_g(v, 'sample_rate')} Hz (0: from the stamps)")


def _import_csv(v) -> str:
    angle = (f"angle {v.get('angle_col')} [{v.get('angle_unit')}]" if v.get("angle_col")
             else f"pulse {v.get('pulse_col')}")
    return (f"time {v.get('time_col')} [{v.get('time_unit')}], drum {v.get('drum_col')} [{v.get('acc_unit')}, "
            f"gravity {v.get('gravity')}], frame {v.get('frame_col') or '(none)'}, {angle}, m0e0 "
            f"{_g(v, 'eccentric_moment')} kg*m, {_g(v, 'sample_rate')} Hz")


_WORDS = {"simulator": _simulator, "estimator": _estimator, "controller": _controller,
          "imu_adapter": _imu_adapter, "import_csv": _import_csv}


def parameters_in_words(section: str, values: Mapping[str, Any]) -> str:
    """One line on the main settings of a recorded node section (its name without namespace
    chooses the words; other nodes: their parameter count)."""
    words = _WORDS.get(section.split("/")[-1])
    return words(values) if words is not None else f"{len(values)} parameter(s)"
