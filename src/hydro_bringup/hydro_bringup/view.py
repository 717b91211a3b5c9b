"""``hydro view [BAG]`` — a local web page of the machine and its signals (viser; no rclpy here).

The 3D scene is :mod:`hydro_bringup.scene` (links from the URDF's visuals, the hydraulic cylinders
between their pivots, chambers coloured by pressure, the platform's legs); beside it, strip charts
of q and q_d per joint (mm or mrad), p_A and p_B per actuator (bar), and the valve commands, each over the last
``window`` seconds up to the time shown, and a table of the values at that time. A bag is replayed
with a time slider and a play button; live (``hydro_bringup.view_node``) the page follows the
newest state. Either way the page is updated at most ``rate`` times per second (the screen rate).
"""
from __future__ import annotations

import time

import numpy as np
import viser
import viser.uplot as up

from .scene import MachineScene
from .timeline import Timeline

BAR = 1e-5
# no shadow maps: they are most of the rendering cost without a GPU (software WebGL) and say nothing
NO_SHADOWS = {"cast_shadow": False, "receive_shadow": False}
COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")


def _fmt(value: float, digits: int = 4) -> str:
    return "—" if not np.isfinite(value) else f"{value:.{digits}f}"


class View:
    """The page: a viser server with the machine's scene, the charts and the readout."""

    def __init__(self, scene: MachineScene, *, host: str = "127.0.0.1", port: int = 8080,
                 window: float = 5.0, title: str = "", replay: Timeline | None = None):
        self.scene = scene
        self.window = float(window)
        self.server = server = viser.ViserServer(host=host, port=port, verbose=False)
        self.port = server.get_port()
        server.gui.configure_theme(control_width="large", show_logo=False, show_share_button=False)
        server.scene.set_up_direction(scene.up)
        plane = {"+z": "xy", "+y": "zx", "+x": "yz"}[scene.up]
        server.scene.add_grid("/ground", width=8.0, height=8.0, plane=plane, cell_size=0.5,
                              section_size=2.0, cell_color=(215, 215, 215), section_color=(170, 170, 170))
        self.handles = {}
        for shape in scene.shapes:
            if shape.kind == "box":
                h = server.scene.add_box(shape.name, dimensions=shape.size, color=shape.color, **NO_SHADOWS)
            elif shape.kind == "cylinder":
                h = server.scene.add_cylinder(shape.name, radius=float(shape.size[0]), height=1.0,
                                              color=shape.color, scale=(1.0, 1.0, float(shape.size[1])),
                                              **NO_SHADOWS)
            else:
                h = server.scene.add_icosphere(shape.name, radius=float(shape.size[0]), color=shape.color,
                                               **NO_SHADOWS)
            self.handles[shape.name] = h
        self._aim_camera()

        gui = server.gui
        self.title = gui.add_markdown(f"**{title or 'hydro view'}** — {scene.kind} `{scene.model.name}`")
        self.legend = gui.add_markdown(
            f"Chambers coloured by pressure: dark blue = tank {self._bar(scene.p_low)} bar → green → dark red = supply {self._bar(scene.p_high)} bar")
        self.show_machine = gui.add_checkbox("machine", initial_value=True)
        self.show_machine.on_update(lambda _: self._set_visible(self.show_machine.value))
        self.replay = replay
        self.slider = self.play = None
        if replay is not None:
            dt = float(np.median(np.diff(replay.t))) if len(replay) > 1 else 1e-3
            self.slider = gui.add_slider("time (s)", min=float(replay.t[0]), max=float(replay.t[-1]),
                                         step=dt, initial_value=float(replay.t[0]))
            self.play = gui.add_checkbox("play", initial_value=False)
            self.speed = gui.add_slider("speed", min=0.1, max=4.0, step=0.1, initial_value=1.0)
        self.status = gui.add_markdown("t = —")
        self.readout = gui.add_markdown("")
        self._charts(gui)
        self._shown = None

    @staticmethod
    def _bar(p: float) -> str:
        return f"{p * BAR:.4g}"

    def _aim_camera(self) -> None:
        frame = self.scene.frame(np.zeros(len(self.scene.joint_names)) if self.scene.kind == "serial"
                                 else np.array([0.65, 0.0, 0.0]))
        pts = np.array([p for p, _ in frame.poses.values()])
        centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        radius = max(float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0))), 0.5)
        up = self.scene.up_vector
        side = np.roll(up, 1) + np.roll(up, 2)          # the two horizontal axes
        direction = side + 0.6 * up
        direction = direction / np.linalg.norm(direction)
        cam = self.server.initial_camera
        cam.position = tuple(centre + 1.35 * radius * direction)
        cam.look_at = tuple(centre)
        cam.up = tuple(up)

    def _set_visible(self, visible: bool) -> None:
        for h in self.handles.values():
            h.visible = visible

    def _charts(self, gui) -> None:
        scales = {"x": up.Scale(time=False, auto=True)}
        self.q_charts, self.p_charts = [], []
        empty = np.zeros(2)
        units = self.units = self._joint_units()
        self._q_series = []
        self._with_q_d = None
        with gui.add_folder("joints: q (solid), q_d (dashed)"):
            for j, name in enumerate(self.scene.joint_names):
                series = (up.Series(label="t (s)"),
                          up.Series(label=f"q {name}", stroke=COLORS[0], width=2),
                          up.Series(label=f"q_d {name}", stroke=COLORS[1], width=1.5, dash=(6.0, 4.0)))
                self._q_series.append(series)
                self.q_charts.append(gui.add_uplot((empty, empty), series[:2], title=f"{name} ({units[j]})",
                                                   scales=scales, aspect=2.6))
        with gui.add_folder("chamber pressures (bar)"):
            for name in self.scene.actuator_names:
                series = (up.Series(label="t (s)"),
                          up.Series(label=f"p_A {name}", stroke=COLORS[1], width=2),
                          up.Series(label=f"p_B {name}", stroke=COLORS[0], width=2))
                self.p_charts.append(gui.add_uplot((empty, empty, empty), series, title=f"{name} (bar)",
                                                   scales=scales, aspect=2.6))
        with gui.add_folder("valve commands (V)"):
            series = (up.Series(label="t (s)"),) + tuple(
                up.Series(label=f"u {name}", stroke=COLORS[k % len(COLORS)], width=1.5)
                for k, name in enumerate(self.scene.actuator_names))
            self.u_chart = gui.add_uplot((empty,) * (1 + len(self.scene.actuator_names)), series,
                                         title="valve commands (V)", scales=scales, aspect=2.0)

    def _joint_units(self) -> list[str]:
        """mm for a prismatic joint (and the platform's z), mrad for a revolute one: uPlot's axes
        print at most three decimals, which in m or rad would flatten a 0.4 mrad tilt to 0."""
        if self.scene.kind == "platform":
            return ["mm", "mrad", "mrad"]
        model = self.scene.robot.model
        return ["mm" if model.joints[j + 1].shortname().startswith("JointModelP") else "mrad"
                for j in range(self.scene.robot.nq)]

    # -- drawing -------------------------------------------------------------------------------
    def show(self, timeline: Timeline, i: int) -> None:
        """Draw sample i of ``timeline``: the machine, the charts up to it, the readout."""
        s = timeline.sample(i)
        pa = s["p_a"] if timeline.has["p_a"] else None
        pb = s["p_b"] if timeline.has["p_b"] else None
        frame = self.scene.frame(s["q"], pa, pb)
        idx = timeline.window(i, self.window, max_points=200)
        t = timeline.t[idx]
        with_q_d = timeline.has["q_d"]        # a series of NaN would blank uPlot's whole chart
        scale = np.array([1e3] * len(self.units))
        with self.server.atomic():
            for name, (pos, wxyz) in frame.poses.items():
                h = self.handles[name]
                h.position = pos
                h.wxyz = wxyz
            for name, height in frame.heights.items():
                self.handles[name].scale = (1.0, 1.0, float(height))
            for name, color in frame.colors.items():
                self.handles[name].color = color
            for j, chart in enumerate(self.q_charts):
                q = timeline.q[idx, j] * scale[j]
                if with_q_d != self._with_q_d:
                    chart.series = self._q_series[j] if with_q_d else self._q_series[j][:2]
                chart.data = (t, q, timeline.q_d[idx, j] * scale[j]) if with_q_d else (t, q)
            self._with_q_d = with_q_d
            for a, chart in enumerate(self.p_charts):
                chart.data = (t, timeline.p_a[idx, a] * BAR, timeline.p_b[idx, a] * BAR)
            self.u_chart.data = (t,) + tuple(timeline.u[idx, a] for a in range(len(self.scene.actuator_names)))
            self.status.content = f"t = {s['t']:.4f} s · sample {i + 1} of {len(timeline)}"
            self.readout.content = self._table(s, scale)
        self._shown = i

    def _table(self, s: dict, scale) -> str:
        rows = ["| joint | unit | q | q_d |", "|---|---|---:|---:|"]
        for j, name in enumerate(self.scene.joint_names):
            rows.append(f"| {name} | {self.units[j]} | {_fmt(s['q'][j] * scale[j], 3)} | "
                        f"{_fmt(s['q_d'][j] * scale[j], 3)} |")
        rows += ["", "| actuator | p_A (bar) | p_B (bar) | u (V) |", "|---|---:|---:|---:|"]
        for a, name in enumerate(self.scene.actuator_names):
            rows.append(f"| {name} | {_fmt(s['p_a'][a] * BAR, 3)} | {_fmt(s['p_b'][a] * BAR, 3)} | "
                        f"{_fmt(s['u'][a])} |")
        return "\n".join(rows)

    # -- replay --------------------------------------------------------------------------------
    def run_replay(self, rate: float = 30.0, stop=None) -> None:
        """Serve the bag until ``stop()`` is true (or for ever): the slider picks the time, ``play``
        advances it at ``speed`` × real time; the page is redrawn only when the sample changes."""
        tl = self.replay
        period = 1.0 / rate
        last = time.monotonic()
        while stop is None or not stop():
            now = time.monotonic()
            if self.play.value:
                t = self.slider.value + (now - last) * self.speed.value
                if t >= tl.t[-1]:
                    t, self.play.value = float(tl.t[-1]), False
                self.slider.value = float(t)
            last = now
            i = tl.index_at(self.slider.value)
            if i != self._shown:
                self.show(tl, i)
            time.sleep(max(0.0, period - (time.monotonic() - now)))

    def close(self) -> None:
        self.server.stop()

