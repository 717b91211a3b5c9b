"""The step host: the lockstep / realtime step protocol of docs/topics.md, written once (no rclpy).

Every node of the control side (controller, feedforward, trajectory, PBVS, camera) is a function of the
plant's steps: it gets stamped inputs — the plant's state of step k (the *clock*) and other stamped
streams (references, feedforwards, images) — and answers with an output stamped with a step.
:class:`StepCore` owns everything about *when* to compute; a node only says *what* (``compute``):

* **inputs are buffered by step** (bounded: ``buffer`` steps ahead of the next step due); a second
  copy of a step is a *duplicate* (the first is kept), an input of a step that never uses it is *not
  needed*, one of a step skipped or given up without it is *late* (the only one of the three that
  is a problem);
* **lockstep**: step j is computed once, in order, when every input it needs is there — the clock
  (the state of step j) and each :class:`Port` whose ``every`` divides j — in whatever order they
  arrived. Its output is the output of step j + ``lead``: 0 for a controller (the command of the state
  it read), 1 for a reference source (the reference of the next step, published ahead). A step whose
  output the plant no longer needs (j + lead < the newest state: the plant went on, e.g. after its
  ``lockstep_timeout``) is skipped. A step without the clock but before the newest one (a state this
  node missed) is computed without it when its output is still needed (a source fills the gap);
* **a repeated state** (the waiting lockstep plant re-sends state k every 0.5 s) re-sends the outputs
  already computed for steps k … k + lead, unchanged;
* **decimation**: ``compute`` runs on steps j % ``decimation`` = 0; in between the last output is
  **held** (re-sent with the step's stamp, ``hold=True``) or nothing is sent (``hold=False``: the
  camera renders every N-th step only);
* **ahead**: a port required only every N steps (a camera frame every N plant steps) lets the steps in
  between be computed as soon as the previous ones are, up to N − 1 steps past the newest state —
  PBVS publishes the N references after a frame at once;
* **timeouts** (lockstep): a port with ``timeout`` (wall s) missing that long after the clock reached
  its step is given to ``compute`` as None (a camera that died: the frame is lost);
* **realtime**: each new state k is computed at once (if k is a compute step) with the newest input
  of each port at or before k; a ``stale`` port whose newest input is missing or older than
  ``max_age`` (s of simulation time, against the state's time) makes the output ``neutral`` (and
  calls ``on_stale``) instead; a ``same_step`` port (joint_states beside hydraulics/state) must have
  the state's own step;
* **a new plant run**: the same plant never goes back (DDS delivers one writer's states in order, a
  repeated state has the newest step), so a state of a step below the newest is a restarted plant:
  the core starts afresh there (:meth:`StepCore.restart`, ``on_stale`` resets the law, ``start`` runs
  again: a source's plan begins at the new state), counted and reported as ``new plant run``. The
  inputs of the new run that came before its first state (a reference source that saw it first)
  are kept for it (lockstep: those more than a few steps below the step due);
* :meth:`StepCore.waiting` says what a lockstep core waits for (the ports of the step due, and
  since when nothing was computed), for the binding's watchdog to log;
* every problem is counted by kind (:attr:`StepCore.counts`) and passed to ``report(kind, reason)``
  (the rclpy binding logs it, throttled, and puts the counts on ``/diagnostics``).

:meth:`StepCore.offer` takes one input and returns the outputs to publish now (:class:`Emit`, in step
order). The in-process runner (hydro_control.runner) drives the same class, so a run in one process
and the DDS process graph compute the same steps from the same inputs by construction.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Callable, NamedTuple

LOCKSTEP, REALTIME = "lockstep", "realtime"
PROBLEMS = ("late", "ahead of the buffer", "skipped", "timeout", "stale", "new plant run")


class StepError(ValueError):
    """A bad step host configuration (names the argument) or input (names the port)."""


def stamp_step(stamp, rate: float) -> tuple[int, float]:
    """(step, t) of a header stamp that must be a step of ``rate`` Hz (the plant stamps its states
    with step·10⁹/rate integer ns); StepError otherwise."""
    return step_of(stamp.sec, stamp.nanosec, rate)


def step_of(sec: int, nanosec: int, rate: float) -> tuple[int, float]:
    ns = sec * 1_000_000_000 + nanosec
    step = round(ns * rate / 1e9)
    if sec < 0 or round(step * 1e9 / rate) != ns:
        raise StepError(f"stamp {sec}.{nanosec:09d} s is not a step of {rate:g} Hz")
    return step, step / rate


@dataclass(frozen=True)
class Port:
    """One stamped input stream. ``every``: needed on steps k % every = 0 only (lockstep); ``stale``:
    realtime uses its newest input and checks its age (else: the same step as the state is needed if
    ``same_step``, or the newest one, possibly None); ``timeout``: lockstep wall seconds before a
    missing input of a step the plant has reached is given up (None: wait for ever)."""
    name: str
    every: int = 1
    stale: bool = False
    same_step: bool = False
    timeout: float | None = None

    def __post_init__(self):
        if not self.name or not isinstance(self.every, int) or self.every < 1:
            raise StepError(f"port {self.name!r}: every must be an integer ≥ 1, got {self.every!r}")
        if self.timeout is not None and not self.timeout > 0:
            raise StepError(f"port {self.name!r}: timeout must be > 0 s, got {self.timeout!r}")


class Emit(NamedTuple):
    """An output to publish: its step, its time (the state's time of that step if known, else step·dt)
    and the value ``compute`` returned (or the held / neutral one)."""
    step: int
    t: float
    value: Any


@dataclass
class _Slot:
    t: float
    value: Any


@dataclass
class StepCore:
    """The step protocol of one node (module docstring). ``compute(step, t, inputs)`` gets the clock's
    and the ports' values of ``step`` by name (None where a port is not required at that step, timed
    out, or — realtime — absent) and returns the output of step + lead (None: nothing to send).
    ``start(step, t, clock_value)`` runs on the first state and returns the outputs of steps
    step … step + lead − 1 (a source's first references) as a list; ``start_waits``: they go out
    only with the first computed step's output (PBVS: the plant then waits at its first step,
    re-sending that state — and the camera that frame — until the first frame has been processed, so
    a frame a reader matched too late for is rendered again, not lost)."""
    clock: Port
    ports: tuple = ()
    compute: Callable = None
    start: Callable | None = None
    mode: str = LOCKSTEP
    lead: int = 0
    decimation: int = 1
    hold: bool = True
    dt: float = 1e-3
    max_age: float = math.inf
    neutral: Any = None
    on_stale: Callable | None = None
    report: Callable | None = None
    buffer: int = 256
    start_waits: bool = False
    counts: Counter = field(default_factory=Counter)

    def __post_init__(self):
        if self.mode not in (LOCKSTEP, REALTIME):
            raise StepError(f"mode must be {LOCKSTEP!r} or {REALTIME!r}, got {self.mode!r}")
        for name, value, lo in (("lead", self.lead, 0), ("decimation", self.decimation, 1), ("buffer", self.buffer, 1)):
            if isinstance(value, bool) or not isinstance(value, int) or value < lo:
                raise StepError(f"{name} must be an integer ≥ {lo}, got {value!r}")
        if not callable(self.compute):
            raise StepError("compute must be callable")
        self.ports = tuple(self.ports)
        names = [self.clock.name] + [p.name for p in self.ports]
        if len(set(names)) != len(names):
            raise StepError(f"port names must differ: {names}")
        self._by_name = {p.name: p for p in (self.clock, *self.ports)}
        self.restart()

    def restart(self) -> None:
        """Forget every input and output, as a new core would (a managed node activated again);
        the counts stay."""
        self._inputs: dict[str, dict[int, _Slot]] = {name: {} for name in self._by_name}
        # how far past the newest state a step may be computed: a port needed only every N steps
        # leaves N − 1 steps that need nothing the plant has not sent yet
        self._ahead = 0 if self.clock.every == 1 else self.clock.every - 1
        self.next: int | None = None            # the next step to compute (None: not started)
        self.newest = -1                        # the newest state's step
        self.done = -1                          # the newest step computed (realtime)
        self.held = None
        self._sent: dict[int, Emit] = {}
        self._since: dict[int, float] = {}      # step → wall time the clock reached it (timeouts)
        self._first: list[Emit] = []            # start outputs waiting for the first computed step
        self._fate: dict[int, str] = {}         # lockstep: what became of the recent steps (computed, …)
        self._early: dict[str, dict[int, _Slot]] = {name: {} for name in self._by_name}   # a new run's, maybe
        self.computed_at: float | None = None    # wall time (offer's now) of the last step computed

    # -- inputs ---------------------------------------------------------------------------------------
    def offer(self, name: str, step: int, t: float, value, now: float = 0.0) -> list[Emit]:
        """Take the input of port ``name`` for ``step`` (time ``t``); return the outputs due now.
        ``now``: the wall clock (s, monotonic) for the ports' timeouts."""
        port = self._by_name.get(name)
        if port is None:
            raise StepError(f"no port {name!r} (ports: {', '.join(self._by_name)})")
        if isinstance(step, bool) or not isinstance(step, int) or step < 0:
            raise StepError(f"{name}: step must be an integer ≥ 0, got {step!r}")
        if port is self.clock:
            return self._on_clock(step, t, value, now)
        self._store(port, step, t, value)
        if self.next is None:
            return []
        return self._advance(now) if self.mode == LOCKSTEP else self._realtime_same_step(port, step)

    def expire(self, now: float) -> list[Emit]:
        """Lockstep: give up the inputs whose ``timeout`` has passed (call it from a timer)."""
        if self.mode != LOCKSTEP or self.next is None:
            return []
        return self._advance(now)

    def _problem(self, kind: str, reason: str) -> None:
        self.counts[kind] += 1
        if self.report is not None:
            self.report(kind, reason)

    def _store(self, port: Port, step: int, t: float, value) -> None:
        slots = self._inputs[port.name]
        base = self.next if self.mode == LOCKSTEP and self.next is not None else max(self.newest, 0)
        if self.mode == LOCKSTEP and self.next is not None and step < self.next:
            fate = self._fate.get(step)
            if step < self.next - self._margin():         # far below: maybe a restarted plant's run
                early = self._early[port.name]
                early[step] = _Slot(t, value)
                if len(early) > self.buffer:
                    del early[next(iter(early))]          # the oldest kept
                if fate is None or fate == "computed":     # kept for a new run, else a copy: no problem
                    self.counts["duplicate" if fate else "before this run"] += 1
                    return
            if step % self.decimation or step % port.every:
                self.counts["not needed"] += 1       # a step that never uses this port (between compute steps)
            elif fate == "computed":
                self.counts["duplicate"] += 1        # a copy re-sent after its step was computed with the first
            else:                                    # its step was skipped or given up without it
                self._problem("late", f"{port.name} of step {step} after that step was {fate or 'passed'}")
            return
        if step > base + self.buffer and self.mode == LOCKSTEP and self.next is not None:
            # (not started: no step to be ahead of — a node activated in a running loop sees the
            # sources' inputs of step 10⁵ first; the newest are kept, below)
            self._problem("ahead of the buffer", f"{port.name} of step {step}, {step - base} steps ahead "
                          f"(buffer {self.buffer})")
            return
        if step in slots and self.mode == LOCKSTEP:
            self.counts["duplicate"] += 1            # a re-sent input: the first one stays
            return
        slots[step] = _Slot(t, value)
        # not started, or realtime (a node lagging the plant must not refuse the inputs ahead of the
        # state it is at — they are the ones it will use): keep the newest
        if (self.next is None or self.mode == REALTIME) and len(slots) > self.buffer:
            del slots[min(slots)]

    # -- the clock ------------------------------------------------------------------------------------
    def _margin(self) -> int:
        """Steps below the newest within which an input or state still belongs to the current run
        (re-sent copies of the recent steps); further below: possibly a new run's."""
        return 2 * (self.lead + self.decimation + self._ahead) + 2

    def _new_run(self, step: int) -> None:
        """A state below the newest: the plant was restarted. Start afresh (inputs, outputs, the
        law through ``on_stale``), keeping what came early for the new run."""
        previous, early = self.newest, self._early
        self.restart()
        for name, slots in early.items():
            self._inputs[name].update((k, v) for k, v in slots.items() if k >= step)
        if self.on_stale is not None:
            self.on_stale()
        self._problem("new plant run", f"{self.clock.name} went back from step {previous} to step {step}: "
                      "the plant was restarted; starting afresh from its new state")

    def waiting(self, now: float):
        """Lockstep, started: (step, names of the ports it still needs, seconds since the last step
        was computed or the core began) while the step due awaits an input other than the clock's
        state, else None."""
        if self.mode != LOCKSTEP or self.next is None or self.next > self.newest + self._ahead:
            return None
        j = self.next
        if j % self.decimation:
            return None
        missing = [p.name for p in self.ports if j % p.every == 0 and j not in self._inputs[p.name]]
        if not missing:
            return None
        return j, missing, now - (self.computed_at if self.computed_at is not None else now)

    def _on_clock(self, step: int, t: float, value, now: float) -> list[Emit]:
        out: list[Emit] = []
        if self.next is not None and step < self.newest:
            self._new_run(step)
        if self.next is not None and step <= self.newest:
            self.counts["repeated state"] += 1
            if self.mode == REALTIME:
                return out
            self._inputs[self.clock.name].setdefault(step, _Slot(t, value))
            out = [self._sent[j] for j in range(step, step + self.lead + 1) if j in self._sent]
            return out + self._advance(now)
        self.newest = step
        self._inputs[self.clock.name][step] = _Slot(t, value)
        if self.next is None:
            out += self._begin(step, t, value, now)
        if self.mode == REALTIME:
            return out + self._realtime(step)
        self._since.setdefault(step, now)
        return out + self._advance(now)

    def _begin(self, step: int, t: float, value, now: float = 0.0) -> list[Emit]:
        """The first state: drop inputs of earlier steps, and send the source's first outputs."""
        self.next = step
        self.computed_at = now
        for slots in self._inputs.values() if self.mode == LOCKSTEP else ():     # realtime: the newest stays
            for k in [k for k in slots if k < step]:
                del slots[k]
        firsts = list(self.start(step, t, value)) if self.start is not None else []
        if self.start is not None and len(firsts) != self.lead:
            raise StepError(f"start must return {self.lead} outputs (steps {step} … {step + self.lead - 1}), "
                            f"got {len(firsts)}")
        firsts = [Emit(step + i, self._time(step + i), v) for i, v in enumerate(firsts) if v is not None]
        if self.start_waits:
            self._first = firsts
            return []
        return [self._keep(e) for e in firsts]

    # -- lockstep -------------------------------------------------------------------------------------
    def _advance(self, now: float) -> list[Emit]:
        out: list[Emit] = []
        while self.next <= self.newest + self._ahead:
            j = self.next
            emit = self._lockstep_step(j, now)
            if emit is False:                       # still waiting for an input of step j
                break
            self.next = j + 1
            self._since.pop(j, None)
            self._fate[j] = "skipped" if j + self.lead < self.newest and emit is None else self._fate.get(j, "computed")
            if emit is not None:
                out += [self._keep(e) for e in self._first] + [self._keep(emit)]
                self._first = []
        self._prune()
        return out

    def _lockstep_step(self, j: int, now: float):
        """The output of step j (an Emit or None), or False while an input of step j is awaited."""
        clock = self._inputs[self.clock.name].get(j)
        passed = j < self.newest                        # the plant is past step j
        if j + self.lead < self.newest:                 # its output comes too late to be used
            self._problem("skipped", f"step {j}: the plant went on to step {self.newest} without it")
            return None
        if j % self.decimation:                         # between compute steps: hold or nothing
            if clock is None and not passed:
                return False
            return self._held(j)
        inputs, missing = {}, []
        if j % self.clock.every == 0:
            if clock is None and not passed:
                return False
        # the clock's value only where it is required: what compute sees never depends on timing
        inputs[self.clock.name] = clock.value if clock is not None and j % self.clock.every == 0 else None
        for port in self.ports:
            slot = self._inputs[port.name].get(j) if j % port.every == 0 else None
            if slot is None and j % port.every == 0:
                missing.append(port)
            inputs[port.name] = slot.value if slot is not None else None
        if missing:
            since = self._since.get(j)
            if any(p.timeout is None for p in missing) or since is None:
                return False
            if now - since < max(p.timeout for p in missing):
                return False
            self._problem("timeout", f"step {j}: no {', '.join(p.name for p in missing)} within "
                          f"{max(p.timeout for p in missing):g} s")
            self._fate[j] = "given up"
        t = clock.t if clock is not None else j * self.dt
        value = self.compute(j, t, inputs)
        self.held, self.computed_at = value, now
        return None if value is None else Emit(j + self.lead, self._time(j + self.lead), value)

    def _held(self, j: int):
        value = self.held if self.held is not None else self.neutral
        if not self.hold or value is None:
            return None
        return Emit(j + self.lead, self._time(j + self.lead), value)

    def _time(self, step: int) -> float:
        slot = self._inputs[self.clock.name].get(step)
        return slot.t if slot is not None else step * self.dt

    def _keep(self, emit: Emit) -> Emit:
        self._sent[emit.step] = emit
        return emit

    def _prune(self) -> None:
        keep = self.newest - 2 * (self.lead + self.decimation + self._ahead) - 2
        for j in [j for j in self._sent if j < keep]:
            del self._sent[j]
        if len(self._fate) > 2 * self.buffer:                # amortised: not a scan per step
            for j in [j for j in self._fate if j < self.newest - self.buffer]:
                del self._fate[j]
        floor = (self.next if self.mode == LOCKSTEP else self.newest - self.buffer)
        for name, slots in self._inputs.items():
            if self.mode == REALTIME and name != self.clock.name and not self._by_name[name].same_step:
                older = [k for k in slots if k <= self.newest]     # keep the newest at or before the state
                if len(older) > 1:
                    keep_step = max(older)
                    for k in older:
                        if k != keep_step:
                            del slots[k]
                continue
            limit = floor if name != self.clock.name else min(floor, self.newest - self.lead - 1)
            for k in [k for k in slots if k < limit]:
                del slots[k]

    # -- realtime -------------------------------------------------------------------------------------
    def _realtime(self, k: int) -> list[Emit]:
        if k % self.decimation:
            emit = self._held(k)
            self.done = k
            self._prune()
            return [self._keep(emit)] if emit is not None else []
        return self._realtime_compute(k)

    def _realtime_same_step(self, port: Port, step: int) -> list[Emit]:
        if port.same_step and step == self.newest and self.done < step and step % self.decimation == 0:
            return self._realtime_compute(step)
        return []

    def _realtime_compute(self, k: int) -> list[Emit]:
        clock = self._inputs[self.clock.name][k]
        inputs = {self.clock.name: clock.value}
        for port in self.ports:
            slots = self._inputs[port.name]
            if port.same_step:
                if k not in slots:
                    return []                           # computed when it arrives
                inputs[port.name] = slots[k].value
                continue
            older = [s for s in slots if s <= k]
            slot = slots[max(older)] if older else None
            if port.stale and (slot is None or clock.t - slot.t > self.max_age):
                age = "none yet" if slot is None else f"{clock.t - slot.t:.3g} s old"
                self._problem("stale", f"{port.name} older than max_input_age: valves to neutral (step {k}: "
                              f"{port.name} {age}, max_input_age {self.max_age:g} s)")
                self.done = k
                self.held = None
                if self.on_stale is not None:
                    self.on_stale()
                self._prune()
                neutral = Emit(k + self.lead, self._time(k + self.lead), self.neutral)
                return [self._keep(neutral)] if self.neutral is not None else []
            inputs[port.name] = slot.value if slot is not None else None
        self.done = k
        value = self.compute(k, clock.t, inputs)
        self.held = value
        self._prune()
        if value is None:
            return []
        return [self._keep(Emit(k + self.lead, self._time(k + self.lead), value))]
