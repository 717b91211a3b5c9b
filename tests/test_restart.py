"""Issue 22.5 on the step protocol (no DDS): a restarted plant — its states go back to a step below
the newest — starts every node's step core afresh (the law reset, a source's start run again), the
new run's inputs that came before its first state are kept for it, and StepCore.waiting says what a
lockstep core waits for. The reference: a fresh core fed the new run alone computes the same."""
import pytest

from hydro_common.steps import REALTIME, Emit, Port, StepCore


def f(step, inputs):
    return (step, tuple(sorted(inputs.items())))


def controller(**kw):
    calls, resets = [], []

    def compute(step, t, inputs):
        calls.append(step)
        return f(step, inputs)
    core = StepCore(Port("state"), (Port("reference"), Port("feedforward")), compute=compute,
                    on_stale=lambda: resets.append(len(calls)), **kw)
    return core, calls, resets


def run(core, steps, first=0, tag=""):
    """A lockstep run of states first … first + steps − 1, each step's inputs before its state."""
    out = []
    for k in range(first, first + steps):
        core.offer("reference", k, k * 1e-3, f"{tag}r{k}")
        core.offer("feedforward", k, k * 1e-3, f"{tag}f{k}")
        out += core.offer("state", k, k * 1e-3, f"{tag}s{k}")
    return out


@pytest.mark.parametrize("killed_at", [2, 3, 5, 40, 300, 1000])
def test_a_restarted_plant_starts_the_controller_afresh_with_the_new_runs_inputs(killed_at):
    core, calls, resets = controller()
    run(core, killed_at)
    # the new run: its sources saw state 0 first, so reference and feedforward 0 come before it
    core.offer("reference", 0, 0.0, "new r0")
    core.offer("feedforward", 0, 0.0, "new f0")
    out = core.offer("state", 0, 0.0, "new s0")
    if not out:
        # killed within a few steps: those early inputs were taken for re-sent copies of the old
        # run's; the waiting plant re-sends state 0 and the sources their inputs of step 0 again
        assert killed_at <= 4
        core.offer("reference", 0, 0.0, "new r0")
        out = core.offer("feedforward", 0, 0.0, "new f0")
    out += run(core, 4, first=1, tag="new ")
    fresh, _, _ = controller()
    assert out == run(fresh, 5, tag="new ")
    assert core.counts["new plant run"] == 1 and resets == [killed_at]
    assert core.counts["late"] == 0


def test_a_plant_killed_at_its_first_state_answers_the_new_one_as_a_repeat():
    """Killed before its first step, the plant's new state 0 is the old one (same model, same start):
    the stored command is the answer."""
    core, calls, resets = controller()
    first = run(core, 1)
    assert core.offer("state", 0, 0.0, "s0") == first and calls == [0]
    assert core.counts["new plant run"] == 0


def test_the_new_runs_step_0_is_computed_from_its_own_inputs():
    core, calls, resets = controller()
    run(core, 1000)         # the old run's record of step 0 is gone: its inputs are "before this run"
    core.offer("reference", 0, 0.0, "new r0")
    core.offer("feedforward", 0, 0.0, "new f0")
    assert core.offer("state", 0, 0.0, "new s0") == [
        Emit(0, 0.0, f(0, {"state": "new s0", "reference": "new r0", "feedforward": "new f0"}))]
    assert calls[-1] == 0 and core.counts["late"] == 0 and core.counts["before this run"] == 2


def test_inputs_of_the_new_run_after_its_first_state_are_used_too():
    core, calls, resets = controller()
    run(core, 50)
    assert core.offer("state", 0, 0.0, "new s0") == []             # waits for the new run's inputs
    core.offer("reference", 0, 0.0, "new r0")
    assert core.offer("feedforward", 0, 0.0, "new f0") == [
        Emit(0, 0.0, f(0, {"state": "new s0", "reference": "new r0", "feedforward": "new f0"}))]


def test_a_repeated_state_is_not_a_new_run():
    core, calls, resets = controller()
    run(core, 10)
    again = core.offer("state", 9, 9e-3, "s9")
    assert again == [Emit(9, 9 * 1e-3, f(9, {"state": "s9", "reference": "r9", "feedforward": "f9"}))]
    assert core.counts["new plant run"] == 0 and resets == []


def test_a_source_begins_again_at_the_new_runs_first_state():
    starts = []

    def start(step, t, value):
        starts.append(step)
        return [f"ref{step}"]
    core = StepCore(Port("state"), compute=lambda step, t, _: f"ref{step + 1}", start=start, lead=1)
    for k in range(20):
        core.offer("state", k, k * 1e-3, None)
    assert core.offer("state", 0, 0.0, None) == [Emit(0, 0.0, "ref0"), Emit(1, 1e-3, "ref1")]
    assert core.offer("state", 1, 1e-3, None) == [Emit(2, 2e-3, "ref2")]
    assert starts == [0, 0] and core.counts["new plant run"] == 1 and core.counts["skipped"] == 0


def test_realtime_a_new_run_resets_the_law_and_uses_the_new_inputs():
    resets = []
    core = StepCore(Port("state"), (Port("reference", stale=True), Port("feedforward", stale=True)),
                    compute=lambda step, t, inputs: f(step, inputs), mode=REALTIME, max_age=0.01,
                    neutral="neutral", on_stale=lambda: resets.append("reset"))
    for k in range(100):
        core.offer("reference", k, k * 1e-3, f"r{k}")
        core.offer("feedforward", k, k * 1e-3, f"f{k}")
        core.offer("state", k, k * 1e-3, f"s{k}")
    # nothing of the new run yet: its inputs are none (the old run's are forgotten), valves neutral
    assert core.offer("state", 0, 0.0, "new s0") == [Emit(0, 0.0, "neutral")]
    assert core.counts["new plant run"] == 1 and resets == ["reset", "reset"]     # the restart, the stale step
    core.offer("reference", 1, 1e-3, "new r1")
    core.offer("feedforward", 1, 1e-3, "new f1")
    assert core.offer("state", 1, 1e-3, "new s1") == [
        Emit(1, 1e-3, f(1, {"state": "new s1", "reference": "new r1", "feedforward": "new f1"}))]


def test_waiting_names_the_ports_of_the_step_due_and_how_long_nothing_was_computed():
    core, calls, resets = controller()
    assert core.waiting(5.0) is None                            # not started
    core.offer("reference", 0, 0.0, "r0", now=1.0)
    core.offer("state", 0, 0.0, "s0", now=1.0)
    assert core.waiting(3.5) == (0, ["feedforward"], 2.5)
    core.offer("feedforward", 0, 0.0, "f0", now=4.0)
    assert core.waiting(4.5) is None                            # step 1's state not there: the clock's wait
    core.offer("state", 1, 1e-3, "s1", now=4.5)
    assert core.waiting(7.0) == (1, ["reference", "feedforward"], 3.0)
    # the plant goes on without step 1 (its lockstep_timeout): still nothing computed since 4.0
    core.offer("state", 2, 2e-3, "s2", now=5.5)
    assert core.waiting(7.0) == (2, ["reference", "feedforward"], 3.0)
