"""``hydro view`` in a real browser (headless Chromium): a recorded bag and a live lockstep run.

The page is opened the way a user opens it; the checks read the screen and the page's text:
the machine is drawn (hiding it changes many pixels of the 3D view), it moves between two times,
the uPlot charts' newest points and the value table equal the bag's values at the time shown, read
by an independent MCAP reader (not the rosbags reader the view uses), and nothing is fetched from
outside localhost.
"""
import sys
import time
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tools"))
from view_browser import ViewPage, changed_pixels, chromium, free_port, install_hint, wait_url  # noqa: E402

from conftest import new_domain_id  # noqa: E402

HYDRO = Path(sys.executable).with_name("hydro")
pytestmark = [pytest.mark.browser, pytest.mark.dds, pytest.mark.slow, pytest.mark.skipif(chromium() is None, reason=install_hint())]


def bag_values(bag: Path) -> dict:
    """Per µs time: q (joint_states), p_a/p_b (hydraulics/state rows 0, 1), q_d (reference row 0),
    u (valve_command) — decoded by the mcap library and its ROS 2 decoder."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    def matrix(msg):
        dims = [d.size for d in msg.layout.dim]
        return np.asarray(msg.data[msg.layout.data_offset:], dtype=float).reshape(dims), msg.data[1]

    out = {}
    with open(next(bag.glob("*.mcap")), "rb") as fh:
        for _, channel, _, msg in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            topic = channel.topic
            if topic == "/joint_states":
                t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
                out.setdefault(round(t * 1e6), {})["q"] = np.asarray(msg.position)
            elif topic in ("/hydraulics/state", "/reference", "/valve_command"):
                values, t = matrix(msg)
                row = out.setdefault(round(t * 1e6), {})
                if topic == "/hydraulics/state":
                    row["p_a"], row["p_b"] = values[0], values[1]
                elif topic == "/reference":
                    row["q_d"] = values[0]
                else:
                    row["u"] = values
    return out


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    """Two short lockstep runs recorded as the demo records them."""
    out = {}
    base = tmp_path_factory.mktemp("view-bags")
    for robot, scenario in (("hdhsm7", "hdhsm7_open_loop"), ("platform3", "platform3_closed_loop")):
        import subprocess
        bag = base / robot
        run = subprocess.run([HYDRO, "launch", REPO / f"config/scenarios/{scenario}.yaml", "--duration", "1.0",
                              "--record", bag, "--log-dir", base / f"{robot}-logs", "--quiet",
                              "--domain-id", str(new_domain_id())],
                             capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stdout + run.stderr
        spans = {name: max(t for t, v in bag_values(bag).items() if name in v) for name in ("q", "p_a", "u")}
        assert min(spans.values()) >= 0.9e6, f"{robot}: the bag ends before t = 0.9 s, the test's second time (µs): {spans}"
        out[robot] = bag
    return out


def _view(launch, *args):
    proc = launch.command(HYDRO, "view", *args, "--port", str(free_port()))
    return proc, wait_url(proc.log, 120)       # a hang guard: hydro view prints its URL once serving


@pytest.mark.timeout(400)
@pytest.mark.parametrize("robot", ["hdhsm7", "platform3"])
def test_bag_replay_draws_the_machine_moves_it_and_shows_the_bags_values(robot, bags, launch, tmp_path):
    bag = bags[robot]
    truth = bag_values(bag)
    proc, url = _view(launch, bag)
    assert f"{robot}," in proc.log()
    with ViewPage(url) as page:
        box = page.scene_box()
        t1 = page.set_time(0.2)
        first = page.screenshot(tmp_path / "t1.png")
        t2 = page.set_time(0.9)
        second = page.screenshot(tmp_path / "t2.png")
        table = page.table()
        legends = {name: page.chart_legend(f"{name} (") for name in list(table)}
        area = (box[2] - box[0]) * (box[3] - box[1])
        page.toggle_machine()
        # the server hides the machine when it hears of the click: the screen changes when it does
        # (an event, waited for frame by frame; the bound is a hang guard, not a speed)
        hang_guard = time.monotonic() + 120
        while True:
            page.frames()
            hidden = page.screenshot(tmp_path / "hidden.png")
            drawn = changed_pixels(second, hidden, box)
            if drawn > 0.01 * area or time.monotonic() > hang_guard:
                break
        assert page.external == [], f"the page fetched from outside localhost: {page.external[:5]}"

    moved = changed_pixels(first, second, box)
    print(f"{robot}: machine covers {drawn} px ({100 * drawn / area:.1f} % of the view), "
          f"{moved} px changed from t = {t1} to {t2} s")
    assert drawn > 0.01 * area                    # the machine is on the screen
    assert moved > 100                            # and it moved (or its chambers changed colour)

    # the bag at the time shown: the last joint_states at or before it, and of each other topic its
    # value at that step or, where the recorder lost it, its last value before (the view holds it)
    times = np.array(sorted(k for k, v in truth.items() if "q" in v))
    key = int(times[times <= round(t2 * 1e6) + 1][-1])
    row = {}
    for k in sorted(k for k in truth if k <= key):
        row.update(truth[k])
    joints = [n for n in table if isinstance(table[n][0], str)]
    actuators = [n for n in table if n not in joints]
    assert len(joints) == len(row["q"]) and len(actuators) == len(row["p_a"])
    for j, name in enumerate(joints):
        unit, q, q_d = table[name]
        assert unit in ("mm", "mrad")                                # shown in mm or mrad: ×1000
        assert q == pytest.approx(row["q"][j] * 1e3, abs=6e-4)
        assert legends[name][f"q {name}"] == pytest.approx(row["q"][j] * 1e3, abs=6e-4)
        assert legends[name]["t (s)"] == pytest.approx(key * 1e-6, abs=6e-4)
        if "q_d" in row:
            assert q_d == pytest.approx(row["q_d"][j] * 1e3, abs=6e-4)
            assert legends[name][f"q_d {name}"] == pytest.approx(row["q_d"][j] * 1e3, abs=6e-4)
        else:
            assert np.isnan(q_d) and f"q_d {name}" not in legends[name]    # no reference: no q_d series
    for a, name in enumerate(actuators):
        p_a, p_b, u = table[name]
        assert p_a == pytest.approx(row["p_a"][a] * 1e-5, abs=6e-4)
        assert p_b == pytest.approx(row["p_b"][a] * 1e-5, abs=6e-4)
        assert legends[name][f"p_A {name}"] == pytest.approx(row["p_a"][a] * 1e-5, abs=6e-4)
        assert legends[name][f"p_B {name}"] == pytest.approx(row["p_b"][a] * 1e-5, abs=6e-4)
        assert u == pytest.approx(row["u"][a], abs=6e-5)


@pytest.mark.timeout(300)
def test_live_view_follows_a_running_lockstep_loop(launch, domain_id, tmp_path):
    run = launch.command(HYDRO, "launch", REPO / "config/scenarios/hdhsm7_open_loop.yaml", "--duration", "120",
                         "--domain-id", str(domain_id), "--quiet", "--log-dir", tmp_path / "logs")
    proc, url = _view(launch, "--window", "2")       # hdhsm7: named by the robot_description it receives
    assert "live, hdhsm7" in proc.log()
    with ViewPage(url) as page:
        box = page.scene_box()
        hang_guard = time.monotonic() + 120          # only against a loop that never starts
        shown = page.shown_time()
        # read once per check: two reads of a page that updates between them differ (the check
        # `shown_time() != shown_time()`, meant for NaN, then never ended on a fast machine)
        while not shown >= 0.1:                       # NaN (no state yet) or the first instants
            assert time.monotonic() < hang_guard, "the live page shows no state\n" + proc.log() + run.log()
            page.frames()
            shown = page.shown_time()
        t1 = page.shown_time()
        first = page.screenshot(tmp_path / "live1.png")
        # new states reach the screen: the readout changes (5 times; its rate only printed)
        fps, updates = page.readout_changes(5)
        page.frames()
        t2 = page.shown_time()
        second = page.screenshot(tmp_path / "live2.png")
        table = page.table()
    print(f"live: t {t1} → {t2} s; browser {fps:.1f} frames/s, time readout changed {updates:.1f} times/s")
    assert t2 > t1                                     # the loop runs on while it is watched
    assert changed_pixels(first, second, box) > 100
    from hydro_dynamics import load_robot
    robot = load_robot("hdhsm7")
    assert set(table) == set(robot.joint_names) | {a.name for a in robot.actuators}
    q = np.array([table[name][1] * 1e-3 for name in robot.joint_names])     # shown in mm / mrad
    assert np.all(q >= robot.model.lowerPositionLimit - 1e-4) and np.all(q <= robot.model.upperPositionLimit + 1e-4)
