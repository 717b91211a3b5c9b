"""Issue 19: what makes MCCPM work (thesis ch. 3) — the cross coupling, not the extra gain.

MCCPM adds K_v·E_r, the error *across* the path (eq. 3.4), to the velocity command. A decoupled loop
of equal gains adds K_v·E, the whole error, per cylinder (E_r := E). At the thesis' sampling
(T_s = 10 ms) and its suggested contour gain K_v ≈ 1/T_s (§3.1: "a gain value, such as reciprocal of
sampling time"), the decoupled loop's total gain K_p + K_v is past what the sampled valve loop
takes: it oscillates. MCCPM puts the high gain only across the path and keeps the contour error
small. Measured here (T1, 3 s, contour ∫ mm·s): K_v = 100: MCCPM 0.50, decoupled 3.0 (K_v = 120:
0.44 against 4.2). At the
shipped K_v = 20 the decoupled loop is the better one (0.63 against MCCPM's 1.26): the gain along
the path helps there too — recorded in docs/EQUATIONS.md."""
import numpy as np
import pytest

from hydro_control.calibration import calibrate
from hydro_control.experiments import thesis_table45 as X
from hydro_control.mccpm import VelocityMCCPM
from hydro_control.registry import load_gains
from hydro_control.runner import run_closed_loop


class Decoupled(VelocityMCCPM):
    """The MCCPM law with E_r := E: the same gains, per cylinder, no cross coupling."""

    def velocity_command(self, m, l_d, ld_d):
        v_a = super(VelocityMCCPM, self).velocity_command(m, l_d, ld_d)
        e = l_d - m.length
        self.last_contour = e
        return v_a + self.gains["Kv"] * e + self.gains["Kiv"] * self.integral


@pytest.fixture(scope="module")
def setup():
    scale = float(np.mean(calibrate(X.make_plant("platform3"))["k1"])) / 1000.0 / X.THESIS_K1_MM
    model = X.make_plant("platform3-thesis-valves", valve_scale=scale)
    gains = load_gains("velocity+mccpm", model=model, robot="platform3", calibration=calibrate(model))
    return scale, model, gains


def contour(setup, cls, kv):
    scale, model, gains = setup
    ref = X.reference_function("T1")
    plant = X.make_plant("platform3-thesis-valves", ref(0.0)[0], scale)
    controller = cls(model, dict(gains, Kv=kv), 10e-3)
    log = run_closed_loop(plant, controller, ref, 3000, every=10, model=model)
    return 1e3 * X.contour_distance(log["length_true"], log["length_ref"], 1e-3).sum() * 1e-3


def test_cross_coupling_beats_a_decoupled_loop_of_equal_gains_at_the_thesis_contour_gain(setup):
    kv = 100.0                                       # ≈ 1/T_s (thesis §3.1)
    coupled, decoupled = contour(setup, VelocityMCCPM, kv), contour(setup, Decoupled, kv)
    assert coupled <= 0.8 * decoupled, (coupled, decoupled)
