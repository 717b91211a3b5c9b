"""hydro_sim.plant_watch (no DDS): the plant's diagnostics rules — overruns over a 5 s window
against the 1 % limit, the watchdog's neutral steps counted with one line when they begin, the
lockstep wait — on a stand-in Health that records what a real one would show."""
from hydro_sim.plant_watch import OVERRUN_LIMIT, WATCHDOG, PlantWatch


class FakeHealth:
    def __init__(self):
        self.conditions, self.totals, self.lines = {}, {}, []

    def count(self, kind, reason, level="warning", always=False, log=True):
        self.totals[kind] = self.totals.get(kind, 0) + 1
        if log:
            self.lines.append(f"{kind}: {reason}")

    def condition(self, kind, reason, level="warning", cleared=None):
        if reason is None:
            if self.conditions.pop(kind, None) is not None and cleared:
                self.lines.append(cleared)
        else:
            if kind not in self.conditions:
                self.lines.append(reason)
            self.conditions[kind] = reason


class FakeMachine:
    def __init__(self):
        self.commanded = False

    def neutral(self):
        self.commanded = False


def test_overruns_above_one_percent_of_the_window_warn_and_clear_when_they_fall_back():
    health = FakeHealth()
    watch = PlantWatch(health)
    steps = overruns = 0
    for second in range(10):                         # 1000 steps a second, 5 overruns: 0.5 %
        steps, overruns = steps + 1000, overruns + 5
        watch.sample(steps, overruns, 0)
    assert "overruns" not in health.conditions
    for second in range(3):                          # 30 a second: the 5 s window passes 1 %
        steps, overruns = steps + 1000, overruns + 30
        watch.sample(steps, overruns, 0)
    assert "overruns" in health.conditions
    fraction = (3 * 30 + 2 * 5) / 5000
    assert fraction > OVERRUN_LIMIT and f"{100 * fraction:.1f} %" in health.conditions["overruns"]
    for second in range(5):
        steps += 1000
        watch.sample(steps, overruns, 0)
    assert "overruns" not in health.conditions and health.lines[-1] == "overruns back under 1 %"


def test_skipped_steps_count_as_overruns():
    health = FakeHealth()
    watch = PlantWatch(health)
    watch.sample(0, 0, 0)
    watch.sample(900, 0, 100)                       # 100 of the 1000 steps due skipped
    assert "10.0 %" in health.conditions["overruns"]


def test_the_watchdog_counts_every_neutral_step_and_logs_when_it_begins():
    health, machine = FakeHealth(), FakeMachine()
    watch = PlantWatch(health)
    for _ in range(100):                            # no commander at all
        watch.stale(machine, None, 0.05)
    machine.commanded = True                         # commands came, then stopped
    for _ in range(50):
        watch.stale(machine, 0.2, 0.05)
    assert health.totals[WATCHDOG] == 150 and not machine.commanded
    assert health.lines == [f"{WATCHDOG}: no valve command yet: valves to neutral",
                            f"{WATCHDOG}: the newest valve command is 200 ms old (watchdog 50 ms): valves to neutral"]


def test_a_lockstep_wait_is_told_after_two_seconds_and_when_the_command_comes():
    health = FakeHealth()
    watch = PlantWatch(health)
    watch.waiting(0, 1.5)
    assert health.lines == []
    watch.waiting(0, 2.0)
    watch.waiting(0, 2.5)
    watch.waiting(0, None)
    assert health.lines == ["waiting for valve_command of step 0: none for 2 s (is the controller running?)",
                            "valve_command of step 0 came"]
