# Set-up for a fresh machine: `make demo` and `make test` each install what is missing first.
VENV ?= .venv
PYTHON_BOOT ?= python3
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
DEBIAN_LIBS := libusb-1.0-0 libgl1
# Optional: the headless browser the page of `softgrasp show` is tested in
# (tests/test_show_browser.py, skipped without it); about 1.5 minutes to install.
BROWSER := chromium

.PHONY: demo test bench lint paper-figures sysdeps venv clean-venv

demo: $(STAMP)
	$(PY) -m softgrasp decompose duck --units mm --json figures/demo_duck_segments.json \
		--figure figures/demo_duck_segments.png --colored-mesh figures/demo_duck_segments.ply --force
	$(PY) -m softgrasp plan duck --units mm --json figures/demo_duck_plan.json \
		--figure figures/demo_duck_plan.png --top 3 --force
	$(PY) -m softgrasp show figures/demo_duck_plan.json --html figures/demo_duck_plan.html \
		--top 3 --force

test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) benchmarks/run_all.py

# The paper's figures (paper_repro/README.md), into the repository's figures/ (about two
# minutes); the scripts alone write to out/<script>/.
paper-figures: $(STAMP)
	$(PY) paper_repro/fig8_eccentricity.py --out figures --force
	$(PY) paper_repro/fig9_decomposition.py --out figures --force
	$(PY) paper_repro/fig10_results.py --out figures --force
	$(PY) paper_repro/stress_model_study.py --out figures --force

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy

venv: $(STAMP)

# open3d's wheel links against these Debian libraries; install them when we may, otherwise say
# what is missing. The browser is optional: installed when we may, otherwise only mentioned.
sysdeps:
	@missing=""; for lib in $(DEBIAN_LIBS); do \
		dpkg-query -W -f='$${Status}' $$lib 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$lib"; \
	done; \
	if [ -n "$$missing" ]; then \
		if [ "$$(id -u)" = "0" ]; then \
			echo "Installing Debian packages:$$missing"; \
			apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; \
		else \
			echo "softgrasp needs these Debian packages, which are missing:$$missing"; \
			echo "Install them with:  sudo apt-get install$$missing"; exit 1; \
		fi; \
	fi
	@if ! command -v chromium >/dev/null 2>&1 && ! command -v chromium-browser >/dev/null 2>&1; then \
		if [ "$$(id -u)" = "0" ]; then \
			echo "Installing Debian package $(BROWSER) (the browser tests of softgrasp show)"; \
			(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(BROWSER)) \
				|| echo "Could not install $(BROWSER): the browser tests of softgrasp show will be skipped"; \
		else \
			echo "Optional: $(BROWSER) is missing, so the browser tests of softgrasp show are skipped;"; \
			echo "install it with:  sudo apt-get install $(BROWSER)"; \
		fi; \
	fi

$(STAMP): pyproject.toml constraints.txt | sysdeps
	@test -x $(PY) || $(PYTHON_BOOT) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -c constraints.txt -e '.[dev,sim,dask,parquet,show,fem,drake]'
	@touch $(STAMP)

clean-venv:
	rm -rf $(VENV)
