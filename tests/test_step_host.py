"""The step protocol of docs/topics.md, tested once, on hydro_common.steps.StepCore (no DDS): every
ordering of inputs, loss, duplicates, late and repeated messages, decimation, a source's lead, a
camera's frames, timeouts and the realtime staleness rule. The reference is the protocol itself: the
command of step k is f(k, inputs of step k), whatever the order the inputs came in."""
import math
import random

import pytest

from hydro_common.steps import REALTIME, Emit, Port, StepCore, StepError


def f(step, inputs):
    """A stand-in controller: its output names exactly what it was computed from."""
    return (step, tuple(sorted(inputs.items())))


def controller(**kw):
    calls = []

    def compute(step, t, inputs):
        calls.append(step)
        return f(step, inputs)
    core = StepCore(Port("state"), (Port("reference"), Port("feedforward")), compute=compute, **kw)
    return core, calls


class Plant:
    """A lockstep plant: publishes state k, steps when the command of k is out (or, ``timeout``, without it)."""

    def __init__(self, core, steps):
        self.core, self.steps, self.k, self.commands = core, steps, 0, {}

    def deliver(self, emits):
        for e in emits:
            self.commands.setdefault(e.step, e.value)        # the first valid command of a step counts


@pytest.mark.parametrize("seed", range(200))
def test_every_ordering_of_the_inputs_gives_each_step_once_from_its_own_inputs(seed):
    rng = random.Random(seed)
    core, calls = controller()
    steps = 12
    plant = Plant(core, steps)
    # references and feedforwards are published ahead: any of them may arrive at any time before
    # their step's state, or after it; each also arrives twice sometimes (re-sent)
    pending = [("reference", k) for k in range(steps)] + [("feedforward", k) for k in range(steps)]
    pending += [x for x in pending if rng.random() < 0.2]
    rng.shuffle(pending)
    state_sent, late = -1, 0
    while plant.k < steps:
        if state_sent < plant.k and (not pending or rng.random() < 0.3):
            plant.deliver(core.offer("state", plant.k, plant.k * 1e-3, f"s{plant.k}"))
            state_sent = plant.k
        elif pending:
            name, k = pending.pop()
            late += k in plant.commands                     # a re-sent copy after its step was computed: a duplicate
            plant.deliver(core.offer(name, k, k * 1e-3, f"{name[0]}{k}"))
        elif rng.random() < 0.5:                            # the waiting plant re-sends its state
            plant.deliver(core.offer("state", plant.k, plant.k * 1e-3, f"s{plant.k}"))
        if plant.k in plant.commands:
            plant.k += 1
    assert calls == list(range(steps))                     # each step once, in order
    for k in range(steps):
        assert plant.commands[k] == f(k, {"state": f"s{k}", "reference": f"r{k}", "feedforward": f"f{k}"})
    assert core.counts["late"] == 0 and core.counts["skipped"] == 0
    assert core.counts["duplicate"] >= late


def test_a_repeated_state_re_sends_the_same_command_without_computing_again():
    core, calls = controller()
    core.offer("reference", 0, 0.0, "r0")
    core.offer("feedforward", 0, 0.0, "f0")
    first = core.offer("state", 0, 0.0, "s0")
    again = core.offer("state", 0, 0.0, "s0")
    assert first == again == [Emit(0, 0.0, f(0, {"state": "s0", "reference": "r0", "feedforward": "f0"}))]
    assert calls == [0] and core.counts["repeated state"] == 1


def test_duplicates_keep_the_first_and_inputs_after_their_step_are_dropped():
    """A second copy of an input is a duplicate (the first stays), also after its step was computed
    with the first; an input of a step that was skipped without it is late (a problem, reported); an
    input of a step that never uses it (between compute steps) is not needed — none is a warning."""
    problems = []
    core, calls = controller(report=lambda kind, reason: problems.append(kind))
    core.offer("reference", 0, 0.0, "r0")
    core.offer("reference", 0, 0.0, "r0-again")
    core.offer("feedforward", 0, 0.0, "f0")
    [emit] = core.offer("state", 0, 0.0, "s0")
    assert emit.value == f(0, {"state": "s0", "reference": "r0", "feedforward": "f0"})
    assert core.offer("reference", 0, 0.0, "r0-re-sent") == []
    assert core.counts["duplicate"] == 2 and core.counts["late"] == 0 and problems == []
    core.offer("state", 1, 1e-3, "s1")
    core.offer("state", 2, 2e-3, "s2")                 # the plant went on without the command of 1
    core.offer("reference", 1, 1e-3, "r1")
    assert core.counts["late"] == 1 and problems == ["skipped", "late"]
    held, _ = controller(decimation=2)
    for k in range(3):
        held.offer("reference", 2 * (k // 2), 0.0, "r")
        held.offer("feedforward", 2 * (k // 2), 0.0, "f")
        held.offer("state", k, 0.0, "s")
    held.offer("reference", 1, 0.0, "r1")              # step 1 holds: its reference is never used
    assert held.counts["not needed"] == 1 and held.counts["late"] == 0


def test_a_lost_input_skips_its_step_once_the_plant_has_gone_on():
    """The reference of step 1 never comes: the plant waits out its lockstep_timeout, steps with
    neutral valves and sends state 2 — the controller skips 1 (counted) and answers 2."""
    core, calls = controller()
    for k in (0, 2):
        core.offer("reference", k, k * 1e-3, f"r{k}")
    for k in (0, 1, 2):
        core.offer("feedforward", k, k * 1e-3, f"f{k}")
    assert [e.step for e in core.offer("state", 0, 0.0, "s0")] == [0]
    assert core.offer("state", 1, 1e-3, "s1") == []
    assert [e.step for e in core.offer("state", 2, 2e-3, "s2")] == [2]
    assert calls == [0, 2] and core.counts["skipped"] == 1


def test_inputs_far_ahead_are_refused_and_the_buffers_stay_bounded():
    core, _ = controller(buffer=10)
    core.offer("state", 0, 0.0, "s0")
    core.offer("reference", 11, 0.0, "r")
    assert core.counts["ahead of the buffer"] == 1
    for k in range(1, 11):
        core.offer("reference", k, 0.0, "r")
    assert len(core._inputs["reference"]) == 10


def test_a_core_activated_in_a_running_loop_takes_the_inputs_that_come_before_its_first_state():
    """A controller activated (or restarted) while the loop is at step 10⁵: the trajectory's reference
    of that step may come before the plant's state; it is neither 'ahead' nor lost, and only the
    newest `buffer` steps are kept until the first state."""
    for core, calls in (controller(buffer=10), controller(buffer=10)):
        core.restart()
        for k in range(100_000, 100_020):
            core.offer("reference", k, k * 1e-3, "r")
        core.offer("feedforward", 100_019, 100.019, "ff")
        assert len(core._inputs["reference"]) == 10 and not any(core.counts[p] for p in ("ahead of the buffer", "late"))
        out = core.offer("state", 100_019, 100.019, "s")
        assert calls == [100_019] and [e.step for e in out] == [100_019]


def test_decimation_computes_every_nth_step_and_holds_the_command_between():
    core, calls = controller(decimation=3)
    out = []
    for k in range(9):
        if k % 3 == 0:
            core.offer("reference", k, k * 1e-3, f"r{k}")
            core.offer("feedforward", k, k * 1e-3, f"f{k}")
        out += core.offer("state", k, k * 1e-3 + 1e-12, f"s{k}")       # the plant's own clock
    assert calls == [0, 3, 6]
    assert [e.step for e in out] == list(range(9))
    for e in out:
        base = e.step - e.step % 3
        assert e.value == f(base, {"state": f"s{base}", "reference": f"r{base}", "feedforward": f"f{base}"})
        assert e.t == e.step * 1e-3 + 1e-12                              # stamped with the state's time


def source(lead=1, **kw):
    calls = []

    def compute(step, t, inputs):
        calls.append(step)
        return f"ref{step + lead}"
    core = StepCore(Port("state"), compute=compute, start=lambda s, t, v: [f"ref{s}"], lead=lead, **kw)
    return core, calls


def test_a_source_answers_state_k_with_the_reference_of_k_plus_1_fills_gaps_and_re_sends():
    core, calls = source()
    assert core.offer("state", 0, 0.0, None) == [Emit(0, 0.0, "ref0"), Emit(1, 1e-3, "ref1")]
    assert core.offer("state", 1, 1e-3, None) == [Emit(2, 2e-3, "ref2")]
    # the state of step 2 is missed: state 3 still gets the reference of step 3 before 4's
    assert [e.value for e in core.offer("state", 3, 3e-3, None)] == ["ref3", "ref4"]
    assert [e.value for e in core.offer("state", 3, 3e-3, None)] == ["ref3", "ref4"]     # repeated
    assert calls == [0, 1, 2, 3]


def pbvs(every=5, timeout=None):
    seen = []

    def compute(step, t, inputs):
        seen.append((step, inputs["frame"], inputs["joints"]))
        return f"ref{step + 1}"
    core = StepCore(Port("joints", every=every), (Port("frame", every=every, timeout=timeout),), compute=compute,
                    start=lambda s, t, q: [f"ref{s}"], lead=1)
    return core, seen


def test_a_frame_every_n_steps_gives_the_n_references_after_it_at_once():
    core, seen = pbvs()
    assert [e.step for e in core.offer("joints", 0, 0.0, "q0")] == [0]          # the start pose
    assert [e.step for e in core.offer("frame", 0, 0.0, "img0")] == [1, 2, 3, 4, 5]
    for k in range(1, 5):
        assert core.offer("joints", k, k * 1e-3, f"q{k}") == []
    assert core.offer("frame", 5, 5e-3, "img5") == []                           # before its state
    assert [e.step for e in core.offer("joints", 5, 5e-3, "q5")] == [6, 7, 8, 9, 10]
    assert [s for s in seen if s[1] is not None] == [(0, "img0", "q0"), (5, "img5", "q5")]
    assert all(q is None for s, img, q in seen if s % 5)                        # no timing-dependent input


def test_the_first_reference_can_wait_for_the_first_frame():
    """start_waits (PBVS, lockstep): the reference of the first step goes out only with those after the
    first frame, so the plant waits at step 0 re-sending its state (and the camera its frame) until a
    frame has been processed; a repeated state before that re-sends nothing."""
    seen = []
    core = StepCore(Port("joints", every=5), (Port("frame", every=5),), lead=1, start_waits=True,
                    compute=lambda step, t, inputs: seen.append(step) or f"ref{step + 1}",
                    start=lambda s, t, q: [f"ref{s}"])
    assert core.offer("joints", 0, 0.0, "q0") == []
    assert core.offer("joints", 0, 0.0, "q0") == []                              # re-sent: still nothing
    assert [e.value for e in core.offer("frame", 0, 0.0, "img0")] == ["ref0", "ref1", "ref2", "ref3", "ref4", "ref5"]
    assert [e.value for e in core.offer("joints", 0, 0.0, "q0")] == ["ref0", "ref1"]


def test_a_frame_that_never_comes_is_given_up_after_its_timeout():
    core, seen = pbvs(timeout=2.0)
    core.offer("joints", 0, 0.0, "q0", now=10.0)
    core.offer("frame", 0, 0.0, "img0", now=10.0)
    core.offer("joints", 5, 5e-3, "q5", now=20.0)
    assert core.expire(21.0) == []
    assert [e.step for e in core.expire(22.5)] == [6, 7, 8, 9, 10]
    assert (5, None, "q5") in seen and core.counts["timeout"] == 1


def test_a_camera_renders_every_nth_state_only_and_answers_a_repeat_with_the_same_frame():
    renders = []

    def compute(step, t, inputs):
        renders.append(step)
        return f"frame{step // 5}"
    core = StepCore(Port("joints"), compute=compute, decimation=5, hold=False)
    out = [e for k in range(11) for e in core.offer("joints", k, k * 1e-3, f"q{k}")]
    assert [(e.step, e.value) for e in out] == [(0, "frame0"), (5, "frame1"), (10, "frame2")]
    assert core.offer("joints", 10, 1e-2, "q10") == [Emit(10, 1e-2, "frame2")] and renders == [0, 5, 10]


def realtime(**kw):
    stale = []
    core = StepCore(Port("state"), (Port("joints", same_step=True), Port("reference", stale=True)),
                    compute=lambda step, t, inputs: f(step, inputs), mode=REALTIME, max_age=0.05,
                    neutral="neutral", on_stale=lambda: stale.append(True), **kw)
    return core, stale


def test_realtime_uses_the_newest_input_and_goes_neutral_when_it_is_too_old():
    core, stale = realtime()
    core.offer("reference", 0, 0.0, "r0")
    core.offer("reference", 3, 0.003, "r3")
    assert core.offer("state", 5, 0.005, "s5") == []                          # waits for joints of 5
    [e] = core.offer("joints", 5, 0.005, "q5")
    assert e == Emit(5, 0.005, f(5, {"state": "s5", "joints": "q5", "reference": "r3"}))
    core.offer("joints", 100, 0.1, "q100")
    [e] = core.offer("state", 100, 0.1, "s100")                               # r3 is 97 ms old
    assert e.value == "neutral" and stale == [True] and core.counts["stale"] == 1
    assert core.offer("state", 99, 0.099, "s99") == []                        # an older state: ignored


def test_a_realtime_node_lagging_the_plant_keeps_the_newest_inputs_ahead_of_it():
    """Realtime: a controller 500 steps behind the plant (its states queued) gets references stamped
    far ahead of the state it is at; the newest are kept (bounded), never refused, so it computes
    again when it reaches them."""
    core, stale = realtime(buffer=100)
    core.offer("joints", 0, 0.0, "q")
    core.offer("state", 0, 0.0, "s")
    for k in range(500, 800):
        core.offer("reference", k, k * 1e-3, f"r{k}")
    assert len(core._inputs["reference"]) == 100 and core.counts["ahead of the buffer"] == 0
    core.offer("joints", 750, 0.75, "q")
    [e] = core.offer("state", 750, 0.75, "s")
    assert e.value == f(750, {"state": "s", "joints": "q", "reference": "r750"})


def test_realtime_decimation_holds_and_a_stale_step_holds_neutral():
    core, stale = realtime(decimation=2)
    core.offer("reference", 0, 0.0, "r0")
    outs = []
    for k in range(4):
        core.offer("joints", k, k * 1e-3, f"q{k}")
        outs += core.offer("state", k, k * 1e-3, f"s{k}")
    assert [e.step for e in outs] == [0, 1, 2, 3] and outs[1].value == outs[0].value
    assert outs[3].value == outs[2].value and outs[2].value != "neutral"
    core.offer("joints", 200, 0.2, "q")
    core.offer("joints", 201, 0.201, "q")
    assert [e.value for e in core.offer("state", 200, 0.2, "s")] == ["neutral"]
    assert [e.value for e in core.offer("state", 201, 0.201, "s")] == ["neutral"]


@pytest.mark.parametrize("kw, what", [({"mode": "fast"}, "mode"), ({"decimation": 0}, "decimation"),
                                      ({"lead": -1}, "lead"), ({"compute": None}, "compute")])
def test_a_bad_configuration_names_the_argument(kw, what):
    args = {"compute": lambda *a: 0, **kw}
    with pytest.raises(StepError, match=what):
        StepCore(Port("state"), **args)


def test_bad_inputs_name_the_port():
    core, _ = controller()
    with pytest.raises(StepError, match="no port 'velocity'"):
        core.offer("velocity", 0, 0.0, 1)
    with pytest.raises(StepError, match="reference: step"):
        core.offer("reference", -1, 0.0, 1)
    with pytest.raises(StepError, match="every"):
        Port("frame", every=0)
    assert math.isinf(StepCore(Port("s"), compute=lambda *a: 0).max_age)
