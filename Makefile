# shadelab — the two set-up commands of README.md: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint browser bench bench-quick install clean study brdf-front

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	@# the kernels of the built-in scene's report, compiled now on every core, so that the first
	@# `shadelab analyze` runs as fast as the next (README: "Timing"); a failure here costs nothing but
	@# that time on the first report
	-$(BIN)/shadelab analyze --prepare
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/shadelab render -o out/default.png
	$(BIN)/shadelab analyze -o out/report

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks

# The browser tests (report, explorer) drive Debian's Chromium through Playwright: installed here when
# it is missing and make runs as root with apt-get; otherwise those tests are skipped with the reason.
browser:
	@if ! command -v chromium >/dev/null 2>&1 && [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; fi

test: $(STAMP) lint browser
	$(BIN)/python -m pytest

# Benchmarks (docs/benchmarks.md). Mitsuba 3 is an optional extra: its llvm variant needs Debian's
# libllvm19, installed here when running as root; without it the Mitsuba rows say why they were skipped.
bench: $(STAMP)
	-$(BIN)/python -m pip install --quiet -e '.[mitsuba]'
	-@if [ "$$(id -u)" = 0 ] && ! ls /usr/lib/*/libLLVM*19.so* /usr/lib/*/libLLVM.so.19* >/dev/null 2>&1; then \
		apt-get install -y -qq libllvm19; fi
	$(BIN)/python -m benchmarks
	$(BIN)/python benchmarks/bench_explorer.py

bench-quick: $(STAMP)
	$(BIN)/python -m benchmarks --quick

# The model study's shipped results (docs/study.md): the full default study (every lobed model × the 100
# measured materials × both losses) on 2 local workers; resumable (run it again after an interruption).
study: $(STAMP)
	$(BIN)/shadelab study -o out/study --workers 2
	mkdir -p src/shadelab/data/study && cp out/study/results.parquet src/shadelab/data/study/results.parquet

clean:
	rm -rf $(VENV) out

# The whole-BRDF fronts shown by the report (shadelab simplify --target T for GGX, Cook–Torrance and
# Torrance–Sparrow; a few minutes each), one folder per target under src/shadelab/data/brdf_front/.
BRDF_TARGETS := ggx cook_torrance torrance_sparrow
brdf-front: $(STAMP)
	for t in $(BRDF_TARGETS); do \
		nice -n 10 $(BIN)/shadelab simplify --target $$t -o out/brdf_$$t --force && \
		mkdir -p src/shadelab/data/brdf_front/$$t && \
		cp out/brdf_$$t/brdf_front.csv out/brdf_$$t/brdf_front.txt out/brdf_$$t/brdf_front.png \
			src/shadelab/data/brdf_front/$$t/ || exit 1; \
	done
