# One name for each of the README's commands. `make check` is the whole test suite.
PYTHON ?= python3

.PHONY: check rust-check py-check fmt demo bench

check: rust-check py-check

rust-check:
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	cargo test -p sievemcl

py-check:
	$(PYTHON) -m ruff check python tests
	$(PYTHON) -m ruff format --check python tests
	$(PYTHON) -m mypy.stubtest sievemcl._core --allowlist tests/stubtest_allowlist.txt
	$(PYTHON) -m pytest -q

fmt:
	cargo fmt --all
	$(PYTHON) -m ruff format python tests
	$(PYTHON) -m ruff check --fix python tests

bench:
	cargo bench -p sievemcl
