# One name for each of the README's commands. `make check` is the whole test suite.
PYTHON ?= python3

.PHONY: check rust-check py-check fmt demo bench docs-config fuzz soak

check: rust-check py-check

rust-check:
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	cargo test -p sievemcl

py-check:
	$(PYTHON) -m ruff check python tests tools
	$(PYTHON) -m ruff format --check python tests tools
	$(PYTHON) -m mypy.stubtest sievemcl._core --allowlist tests/stubtest_allowlist.txt
	$(PYTHON) -m pytest -q

fmt:
	cargo fmt --all
	$(PYTHON) -m ruff format python tests tools
	$(PYTHON) -m ruff check --fix python tests tools

bench:
	cargo bench -p sievemcl

# The fuzz targets of tests/test_fuzz.py for a long run, coverage-guided (atheris) where it
# installs, else hypothesis; FUZZ_SECONDS per target (default 60). Reports cases per second and
# every failure found (tools/fuzz.py).
FUZZ_SECONDS ?= 60
fuzz:
	$(PYTHON) tools/fuzz.py --seconds $(FUZZ_SECONDS)

# One hour of the localizer over a looped simulated log (tools/soak.py): RSS and latency every
# 10 s to soak-out/soak.csv and soak.png; fails on RSS growth > 5 % or CPU-time p99 drift > 20 %.
# SOAK_SECONDS=60 make soak for a short run.
soak:
	$(PYTHON) tools/soak.py

# docs/config.md's parameter tables, generated from the core's key table.
docs-config:
	$(PYTHON) -c "import pathlib, sievemcl.config as c; p = pathlib.Path('docs/config.md'); p.write_text(c.render_docs(p.read_text()))"
