# Two entry points for a fresh machine: `make demo` and `make test`.
# Both create .venv and install the pinned versions of constraints.txt into it.

PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.installed
DATA   ?= data/smoke

.PHONY: demo test install clean browser egl

$(STAMP): pyproject.toml constraints.txt $(wildcard nkf/csrc/*.cpp nkf/csrc/*.h)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[test]'
	@# the fused C++ kernel (nkf/csrc); without a compiler the methods fall back to torch, with a notice
	-$(BIN)/python -m nkf.fused
	touch $(STAMP)

install: $(STAMP)

RESULTS ?= results/demo

demo: $(STAMP) egl
	$(BIN)/nkf-bench datagen --preset smoke --out $(DATA)
	$(BIN)/nkf-bench datagen preview --data $(DATA) --out $(DATA)/preview.png
	$(BIN)/nkf-bench --no-progress reproduce all --preset smoke --data $(dir $(DATA)) --out $(RESULTS)
	@echo "preview: $(DATA)/preview.png  results: $(RESULTS)/results.sqlite  report: $(RESULTS)/report/index.html"

# headless Chromium for the report-page tests; installed with apt when missing and
# running as root, otherwise those tests are skipped
browser:
	@command -v chromium >/dev/null || command -v chromium-browser >/dev/null || \
	command -v google-chrome >/dev/null || \
	if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver; \
	else \
		echo "chromium not found and not root: the browser tests will be skipped"; \
	fi

# off-screen OpenGL (EGL + Mesa) for pyvista's pictures and the virtual range scanner; installed with apt
# when missing and running as root, otherwise pictures fall back to matplotlib and the scan tests are skipped
egl:
	@if command -v dpkg >/dev/null && ! dpkg -s libegl1 libegl-mesa0 libgl1-mesa-dri >/dev/null 2>&1; then \
		if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
			apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libegl1 libegl-mesa0 libgl1-mesa-dri; \
		else \
			echo "EGL libraries missing and not root: pictures fall back to matplotlib, virtual scans are unavailable"; \
		fi; \
	fi

test: $(STAMP) browser egl
	$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) data/smoke results/demo .pytest_cache
