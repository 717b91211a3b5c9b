# hydro — `make demo` and `make test` set everything up on a fresh machine (Python, pip, gcc, make).
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
PKGS   := src/hydro_common src/hydro_dynamics src/hydro_sim src/hydro_control src/hydro_vision src/hydro_studies src/hydro_bringup
SOURCES := $(shell find src config ros2_ws/bootstrap.py -type f -not -path '*/__pycache__/*' \
             -not -path '*/build/*' -not -path '*.egg-info*' 2>/dev/null)
OUT    ?= results

# The venv is the ament prefix of our packages (see ros2_ws/bootstrap.py).
export AMENT_PREFIX_PATH := $(abspath $(VENV))
unexport _ROS_WHEELS_BOOTSTRAP_COMPLETE

.PHONY: venv dev demo test test-fast bench soak stalls urdf screenshots browser clean

venv: $(VENV)/.hydro-installed

$(VENV)/.deps-installed: requirements.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet -r requirements.txt
	touch $@

# ROS interface packages that have no wheel (control_msgs: FollowJointTrajectory for MoveIt; tf2_msgs:
# /tf), generated from ros2_ws/interfaces/ into the venv after the Python deps (ros2_ws/build_interfaces.py,
# about 1.5 min); the script caches the build under a hash of its inputs (.venv/.interfaces-<hash>), so a
# rerun with nothing changed does nothing. An order-only prerequisite of both installs below.
INTERFACE_INPUTS := $(shell find ros2_ws/interfaces -type f 2>/dev/null) ros2_ws/build_interfaces.py
$(VENV)/.interfaces-built: $(VENV)/.deps-installed $(INTERFACE_INPUTS)
	$(PY) ros2_ws/build_interfaces.py
	touch $@

# Regular (not editable) install: puts package markers and share/<pkg> into the venv's ament index.
# It replaces a development install (make dev): its share/<pkg> links are removed first (rm does not
# follow them), so nothing is written through them into the source tree.
$(VENV)/.hydro-installed: $(VENV)/.deps-installed $(SOURCES) | $(VENV)/.interfaces-built
	rm -f $(VENV)/.hydro-dev
	rm -rf $(addprefix $(VENV)/share/,$(notdir $(PKGS)))
	$(PY) -m pip install --quiet --no-deps --no-build-isolation --force-reinstall $(PKGS)
	$(PY) ros2_ws/bootstrap.py
	rm -rf $(addsuffix /build,$(PKGS)) $(addsuffix /*.egg-info,$(PKGS))
	touch $@

# Development install (README "Development"): every package editable (pip install -e), so an edit under
# src/ or config/ is seen at once by Python, the node executables and `ros2 run`; ros2_ws/bootstrap.py
# links share/<pkg> (package.xml, config folders, launch files) to the source tree and writes
# lib/<pkg>/<exe>. Redone only when a setup.py, setup.cfg or package.xml changes (a new executable or
# config folder). make venv / make test replace it by the regular install; make dev switches back.
DEV_INPUTS := $(foreach p,$(PKGS),$(p)/setup.py $(p)/setup.cfg $(p)/package.xml) src/hydro_setup.py \
              ros2_ws/bootstrap.py
dev: $(VENV)/.hydro-dev

$(VENV)/.hydro-dev: $(VENV)/.deps-installed $(DEV_INPUTS) | $(VENV)/.interfaces-built
	rm -f $(VENV)/.hydro-installed
	rm -rf $(addprefix $(VENV)/share/,$(notdir $(PKGS)))
	$(PY) -m pip install --quiet --no-deps --no-build-isolation $(foreach p,$(PKGS),-e $(p))
	# what a regular install leaves behind in site-packages after pip removed its files (numba's
	# caches in __pycache__) would be a namespace package that hides the editable one
	$(PY) -c "import shutil, sysconfig; [shutil.rmtree(f'{sysconfig.get_paths()[\"purelib\"]}/{p}', True) for p in '$(notdir $(PKGS))'.split()]"
	$(PY) ros2_ws/bootstrap.py
	rm -rf $(addsuffix /build,$(PKGS)) $(addsuffix /*.egg-info,$(PKGS))
	touch $@

# The unit tier (pytest.ini's markers): no node processes or DDS, nothing slow, no browser, no network
# namespaces; on the development install, so it tests the working tree as it is (≤ 2 min here).
FAST := not dds and not slow and not browser and not netns
test-fast: $(VENV)/.hydro-dev
	$(PY) -m pytest -q -n 2 --dist loadgroup -m "$(FAST)" tests

# The hdhsm7 plant and its valve signal in lockstep, recorded to a rosbag2 (MCAP) bag, then a results
# table and plots; the closed loop (platform3: plant, trajectory, feedforward, computed-force
# controller), recorded and reported with its tracking errors; the seed-000 study; and seed 003's
# visual servoing loop (plant, camera, PBVS, backstepping controller), recorded and reported, with
# the pbvs-closed-loop experiment's table and plots.
demo: venv
	rm -rf $(OUT)/demo
	$(VENV)/bin/hydro launch config/scenarios/hdhsm7_open_loop.yaml --record $(OUT)/demo/bag \
	    --log-dir $(OUT)/demo/logs --quiet
	$(VENV)/bin/hydro report $(OUT)/demo/bag --out $(OUT)/demo
	rm -rf $(OUT)/closed_loop
	$(VENV)/bin/hydro launch config/scenarios/platform3_closed_loop.yaml --record $(OUT)/closed_loop/bag \
	    --log-dir $(OUT)/closed_loop/logs --quiet
	$(VENV)/bin/hydro report $(OUT)/closed_loop/bag --out $(OUT)/closed_loop
	$(VENV)/bin/hydro-study hdhsm --out $(OUT)/hdhsm
	rm -rf $(OUT)/pbvs
	$(VENV)/bin/hydro launch config/scenarios/pbvs_arm5_closed_loop.yaml --record $(OUT)/pbvs/bag \
	    --log-dir $(OUT)/pbvs/logs --quiet
	$(VENV)/bin/hydro report $(OUT)/pbvs/bag --out $(OUT)/pbvs
	$(VENV)/bin/hydro experiment pbvs-closed-loop --out $(OUT)/pbvs/experiment
	@echo "watch a run in the browser: $(VENV)/bin/hydro view $(OUT)/closed_loop/bag   (or $(OUT)/demo/bag, $(OUT)/pbvs/bag; live: $(VENV)/bin/hydro view)"

# two pytest-xdist workers; a module's tests with a module-scoped fixture (xdist_group) share one
test: venv browser
	$(PY) -m pytest -q -n 2 --dist loadgroup tests

# headless Chromium for tests/test_view.py (Debian's package; Playwright's own download cannot run
# here). Installed only when missing and when apt can; otherwise those tests skip and say why.
browser:
	@command -v chromium >/dev/null 2>&1 || { command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ] \
	    && (DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null 2>&1 \
	        || (apt-get update -q >/dev/null 2>&1 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null 2>&1)) \
	    && echo "installed chromium for the browser tests"; } \
	    || echo "no chromium and none installable: tests/test_view.py will skip"

bench: venv
	for f in bench/bench_*.py; do $(PY) $$f || exit 1; done

# 60 s: the realtime plant flooded with valid and invalid commands at ~10 kHz while its commander is
# killed and restarted twice (issue 13; not part of make test)
soak: venv
	$(PY) bench/soak.py

# 50 starts of the four-process lockstep loop (platform3_closed_loop), nodes in a random order with
# random delays, beside a CPU burner per core: a start not at step 200 within 30 s is a stall (issue 20;
# not part of make bench or make test). STALLS_ARGS: more options, e.g. --starts 10 --seed 3
stalls: venv
	$(PY) bench/startup_stalls.py --burn $(STALLS_ARGS)

urdf: venv
	$(PY) tools/gen_urdf.py

# results/view/{hdhsm7,platform3}.png (the README's pictures) from the demo's bags, and the browser's
# frame rate while they play
screenshots: venv browser
	$(PY) tools/view_screenshots.py --out $(OUT)/view

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
