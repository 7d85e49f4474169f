"""Small rclpy helpers shared by every hcs node (the only hcs_common module that
imports rclpy). Parameters have no defaults in code: their values come from the
node's YAML in config/ (one source of truth); code holds types, ranges, docs."""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import Callable, Iterable

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy._rclpy_pybind11 import RCLError
from rclpy.parameter import Parameter

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE

_TYPES = {
    'double': Parameter.Type.DOUBLE,
    'int': Parameter.Type.INTEGER,
    'bool': Parameter.Type.BOOL,
    'string': Parameter.Type.STRING,
    'double_array': Parameter.Type.DOUBLE_ARRAY,
    'int_array': Parameter.Type.INTEGER_ARRAY,
    'string_array': Parameter.Type.STRING_ARRAY,
}


class ParameterConfigError(RuntimeError):
    pass


@dataclass
class ParamSpec:
    name: str
    kind: str  # one of _TYPES
    description: str
    min: float | None = None
    max: float | None = None
    read_only: bool = False
    # used only when the params file does not set it; None = required in YAML
    fallback: object = None


def _descriptor(spec: ParamSpec) -> ParameterDescriptor:
    d = ParameterDescriptor(name=spec.name, type=_TYPES[spec.kind].value,
                            description=spec.description, read_only=spec.read_only)
    if spec.min is not None or spec.max is not None:
        lo = spec.min if spec.min is not None else -sys.float_info.max
        hi = spec.max if spec.max is not None else sys.float_info.max
        if spec.kind == 'double':
            d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
        elif spec.kind == 'int':
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    return d


def declare_parameters(node, specs: Iterable[ParamSpec]) -> dict:
    """Declare typed, ranged parameters; their values must come from the YAML.

    Raises ParameterConfigError naming every missing or invalid parameter."""
    values, missing, bad = {}, [], []
    for spec in specs:
        desc = _descriptor(spec)
        try:
            p = node.declare_parameter(spec.name, _TYPES[spec.kind], desc)
        except Exception as exc:  # out-of-range or wrongly typed override
            bad.append(f'{spec.name}: {exc}')
            continue
        value = p.value
        if value is None:
            if spec.fallback is None:
                missing.append(spec.name)
                continue
            value = spec.fallback
            node.set_parameters([Parameter(spec.name, _TYPES[spec.kind], value)])
        problem = check_value(spec, value)
        if problem:
            bad.append(f'{spec.name}: {problem}')
            continue
        values[spec.name] = value
    if missing or bad:
        parts = []
        if missing:
            parts.append('missing from the params file: ' + ', '.join(missing))
        if bad:
            parts.append('invalid: ' + '; '.join(bad))
        raise ParameterConfigError(f'{node.get_name()}: ' + ' | '.join(parts))
    return values


def check_value(spec: ParamSpec, value) -> str | None:
    """Why `value` is not acceptable for `spec` (None when it is)."""
    if spec.kind == 'double':
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            return f'expected a number, got {value!r}'
        if not math.isfinite(value):
            return f'must be finite, got {value}'
    if spec.kind in ('double', 'int'):
        if spec.min is not None and value < spec.min:
            return f'{value} is below the minimum {spec.min}'
        if spec.max is not None and value > spec.max:
            return f'{value} is above the maximum {spec.max}'
    if spec.kind == 'double_array':
        if any(not math.isfinite(v) for v in value):
            return 'all elements must be finite'
    return None


def finite_guard(specs: Iterable[ParamSpec]) -> Callable:
    """An on-set-parameters callback rejecting NaN/inf and out-of-range values
    (rclpy's range check lets NaN through)."""
    by_name = {s.name: s for s in specs}

    def _cb(params):
        for p in params:
            spec = by_name.get(p.name)
            if spec is None:
                continue
            problem = check_value(spec, p.value)
            if problem:
                return SetParametersResult(successful=False, reason=f'{p.name}: {problem}')
        return SetParametersResult(successful=True)
    return _cb


def now_msg(node):
    return node.get_clock().now().to_msg()


def diag_status(name: str, level: int, message: str, values: dict | None = None,
                hardware_id: str = '') -> DiagnosticStatus:
    st = DiagnosticStatus(level=bytes([level]) if isinstance(level, int) else level,
                          name=name, message=message, hardware_id=hardware_id)
    st.values = [KeyValue(key=str(k), value=_text(v)) for k, v in (values or {}).items()]
    return st


def _text(v) -> str:
    if isinstance(v, float):
        return f'{v:.6g}'
    return str(v)


class DiagnosticsPublisher:
    """Publishes what `collect()` returns (a list of DiagnosticStatus) on
    /diagnostics every period_s, and on demand with publish_now()."""

    def __init__(self, node, collect: Callable[[], list], period_s: float = 1.0):
        self._node = node
        self._collect = collect
        self._pub = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._timer = node.create_timer(period_s, self.publish_now)

    def publish_now(self):
        arr = DiagnosticArray()
        arr.header.stamp = now_msg(self._node)
        try:
            arr.status = list(self._collect())
        except Exception as exc:  # diagnostics must never kill a node
            arr.status = [diag_status(self._node.get_name(), ERROR, f'diagnostics failed: {exc}')]
        self._pub.publish(arr)


def apply_realtime(nodes) -> str | None:
    """Nodes on the control path carry `realtime_priority` (a declared parameter): the
    process (all its threads, DDS and CAN receive included) gets the highest of them as
    SCHED_FIFO priority (hcs_common.realtime). Each such node gets `realtime_status` for
    its /diagnostics. Nodes without it (tuner, recorder) stay time-shared. The
    process's start-up heap is frozen out of the cyclic collector (realtime.freeze_heap:
    a full collection would otherwise stall the loop for ~16 ms)."""
    from hcs_common.realtime import apply_to_process, freeze_heap
    rt = [n for n in nodes if getattr(n, 'realtime_priority', None) is not None]
    if not rt:
        return None
    freeze_heap()
    status = apply_to_process(max(int(n.realtime_priority) for n in rt))
    for n in rt:
        n.realtime_status = status
    log = rt[0].get_logger()
    (log.warning if status.startswith('denied') else log.info)(f'scheduling: {status}')
    return status


EXECUTORS = ('events', 'single')
EXECUTOR_PARAM = ParamSpec(
    'executor', 'string',
    'events: rclpy.experimental.EventsExecutor (about half the CPU per callback of the '
    'default executor, measured on the controller: 68 -> 33-40 % of a core) | single: '
    'rclpy SingleThreadedExecutor', read_only=True)


def executor_kind(nodes) -> str:
    """The executor the nodes' `executor` parameters name ('single' when none declares
    one); nodes sharing a process must agree."""
    declared = [getattr(n, 'p', None) or getattr(n, 'params', None) or {} for n in nodes]
    kinds = {d['executor'] for d in declared if 'executor' in d}
    bad = kinds - set(EXECUTORS)
    if bad:
        raise ValueError(f'parameter executor: {", ".join(sorted(bad))} is not one of {", ".join(EXECUTORS)}')
    if len(kinds) > 1:
        raise ValueError(f'parameter executor: nodes in one process name {" and ".join(sorted(kinds))}')
    return kinds.pop() if kinds else 'single'


def make_executor(kind: str):
    """The executor. A SIGINT that shuts rclpy down half-way through
    rclpy.executors.Executor.__init__ (its guard conditions need a valid context)
    leaves an object without `_sigint_gc`, whose __del__ then prints an
    AttributeError traceback at exit; the attribute is set before __init__ runs."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()   # a C++ object: nothing half-built is left behind
    executor = SingleThreadedExecutor.__new__(SingleThreadedExecutor)
    executor._sigint_gc = None
    try:
        executor.__init__()
    except Exception:
        if rclpy.ok():
            raise
        # a shut-down context has no handle (TypeError) or is invalid (RCLError)
        raise ExternalShutdownException() from None
    return executor


def run_nodes(factories: list[Callable[[], object]], args=None) -> int:
    """rclpy.init, build the nodes, spin them on one executor (their `executor`
    parameter), shut down cleanly.

    SIGINT/SIGTERM end the spin without a traceback, also when they come while the
    nodes are still being built. A ParameterConfigError or a config error raised by a
    factory prints one clear line and returns 2."""
    from hcs_common.realtime import apply_to_process, startup_priority
    early = startup_priority(sys.argv if args is None else args)
    if early:
        # before the first node creates the DDS participant, whose threads inherit it
        # (realtime.py); apply_realtime below sets the final policy and reports it
        apply_to_process(early)
    rclpy.init(args=args)
    nodes = []
    rc = 0
    try:
        try:
            for make in factories:
                nodes.append(make())
            kind = executor_kind(nodes)
        except (ParameterConfigError, ValueError, FileNotFoundError) as exc:
            print(f'[hcs] configuration error: {exc}', file=sys.stderr, flush=True)
            return 2
        if not rclpy.ok():
            return rc   # SIGINT landed while the nodes were built: its handler shut rclpy down
        apply_realtime(nodes)
        executor = make_executor(kind)
        for n in nodes:
            executor.add_node(n)
        if kind == 'events':
            # EventsExecutor.spin() of Jazzy rclpy 7.1.5 runs no timers and does not
            # return on shutdown; spin_once in a loop does both (as the recorder does)
            while rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
        else:
            executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise
        # the same, between that check and the executor's construction
    finally:
        for n in nodes:
            closer = getattr(n, 'close', None)
            try:
                if closer:
                    closer()
                n.destroy_node()
            except Exception:  # noqa: BLE001 - shutting down anyway
                pass
        if rclpy.ok():
            rclpy.shutdown()
    return rc
