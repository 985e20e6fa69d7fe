# Two commands on a fresh machine: `make run` opens the studio, `make test` runs every test headless.
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
PYTHON ?= python3

.PHONY: run test lint bench docs clean-venv syscheck

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	@# compile the numba loops once now (the CPU frame, the renderer's CPU passes: into __pycache__), not on the first frame
	$(PY) -c "from facecore.compiled import warm; warm(); from app.render.cpu_passes import warm; warm()"
	touch $(STAMP)

run: $(STAMP)
	@scripts/check_system.sh run
	$(VENV)/bin/mien studio

syscheck:
	@scripts/check_system.sh test

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy facecore

# A separate environment with the face landmark detector for the tests of `mien rig` without --landmarks
# (app/landmarks): mediapipe 0.10.21 pins numpy<2 and brings several hundred MB, so it stays out of
# .venv; the tests reach it through MIEN_LANDMARK_PYTHON.
LM_VENV  ?= .venv-landmarks
LM_STAMP := $(LM_VENV)/.installed

$(LM_STAMP):
	$(PYTHON) -m venv $(LM_VENV)
	echo "*" > $(LM_VENV)/.gitignore  # ignored by git without touching .gitignore
	$(LM_VENV)/bin/python -m pip install -q --upgrade pip
	$(LM_VENV)/bin/python -m pip install -q "mediapipe==0.10.21"
	touch $(LM_STAMP)

# The Khronos glTF validator (npm) that the export tests run.
tools/node_modules/.installed: tools/package.json tools/package-lock.json
	cd tools && npm ci --silent --no-audit --no-fund
	touch $@

test: syscheck $(STAMP) $(LM_STAMP) tools/node_modules/.installed lint
	MIEN_LANDMARK_PYTHON=$(abspath $(LM_VENV))/bin/python xvfb-run -a -s "-screen 0 1600x1000x24" $(PY) -m pytest -q --durations=25

bench: $(STAMP)
	$(VENV)/bin/mien bench --quick

# Every picture in docs/: renders (headless EGL) and the guide's studio screenshots (a real window, Xvfb);
# then the model's figures, the dataset's contact sheet and the generated parts (docs/cli.md, the controls table, the measured numbers
# from docs/_generated/; `$(PY) scripts/make_doc_reference.py --measure` measures those again).
docs: $(STAMP)
	$(VENV)/bin/mien docs-images docs
	xvfb-run -a -s "-screen 0 1600x1000x24" $(PY) -m app.studio.guide docs
	$(PY) scripts/make_model_figures.py docs
	$(PY) scripts/make_dataset_sheet.py docs
	$(PY) scripts/make_doc_reference.py

clean-venv:
	rm -rf $(VENV)
