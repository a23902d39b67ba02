# The two commands of the README. Both create (or reuse) .venv/ in the repository root.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= demo_output

.PHONY: demo test bench docs screenshots clean-cache

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	MPLBACKEND=Agg $(BIN)/hand-ocp demo --out $(OUT)

test: $(STAMP)
	$(BIN)/hand-ocp info  # builds the symbolic bridge on first use, with progress on stderr
	MPLBACKEND=Agg $(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python -m benchmarks.run_all

docs: $(STAMP)  # regenerate the generated data and tables (muscle file, docs tables)
	$(BIN)/python -c "from hand_ocp.model import muscle_design; print('wrote', muscle_design.write_default_file())"
	$(BIN)/python -c "from hand_ocp import Hand; from hand_ocp.reports import markdown; markdown.update_docs(Hand.default(), 'docs/muscles.md')"
	$(BIN)/python -c "from hand_ocp import Hand; from hand_ocp.reports import postures; print('wrote', *postures.write_task_motions(Hand.default()))"
	$(BIN)/python -c "from hand_ocp import Hand; from hand_ocp.reports import feasibility; print('wrote', feasibility.update_capacity_doc(Hand.default(), 'docs/capacity.md'))"

screenshots: $(STAMP)  # docs/viewer_rest.png, docs/viewer_fist.png: the browser view in headless Chromium (apt-get install chromium)
	$(BIN)/python -c "from hand_ocp import Hand; from hand_ocp.reports import demo; print('wrote', *demo.docs_screenshots(Hand.default(), 'docs'))"

clean-cache:
	rm -rf $${HAND_OCP_CACHE:-$${XDG_CACHE_HOME:-$$HOME/.cache}/hand_ocp}
