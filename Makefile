# Two commands: `make demo` and `make test`. Both create .venv from the lock
# (requirements/lock.txt: the exact versions the suite passed with) and install the project.
# docs/install.md: the lock, `make lock` to refresh it, `make test-oldest` for the lower bounds.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
LOCK := requirements/lock.txt
OLDEST := requirements/oldest.txt
OLDEST_VENV := .venv-oldest
LOCK_VENV := .venv-lock

.PHONY: demo test test-oldest validate countermeasures install lock clean

# A changed lock or pyproject rebuilds the venv from scratch, so nothing outside the lock stays.
# pip and setuptools come first from the same constraints; the project is then built with
# that setuptools (--no-build-isolation), so the build backend is pinned too.
$(STAMP): pyproject.toml $(LOCK)
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -c $(LOCK) pip setuptools
	$(BIN)/python -m pip install --quiet --no-build-isolation -c $(LOCK) -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/python tools/demo.py demo-output

test: $(STAMP)
	$(BIN)/python -m pytest -q

validate: $(STAMP)
	$(BIN)/python tools/validate.py

# The countermeasure study on the reference engine (docs/countermeasures.md); resumes.
# All five variants at 15 speeds: about 5 min on 2 cores. COUNTERMEASURES_VARIANTS=scissor,... for fewer.
COUNTERMEASURES_SPEEDS ?= 600:2000:100
COUNTERMEASURES_VARIANTS ?= all
countermeasures: $(STAMP)
	$(BIN)/engine-model countermeasures --speeds $(COUNTERMEASURES_SPEEDS) --cycles auto \
	    --variants $(COUNTERMEASURES_VARIANTS) -o countermeasures-output

# The lowest versions pyproject.toml claims (requirements/oldest.txt), in a venv of their own.
$(OLDEST_VENV)/.installed: pyproject.toml $(OLDEST)
	rm -rf $(OLDEST_VENV)
	$(PYTHON) -m venv $(OLDEST_VENV)
	$(OLDEST_VENV)/bin/python -m pip install --quiet -c $(LOCK) pip
	$(OLDEST_VENV)/bin/python -m pip install --quiet -c $(OLDEST) setuptools
	$(OLDEST_VENV)/bin/python -m pip install --quiet --no-build-isolation -c $(OLDEST) -e '.[dev]'
	touch $@

test-oldest: $(OLDEST_VENV)/.installed
	$(OLDEST_VENV)/bin/python -m pytest -q

# Refresh the lock: resolve pyproject's ranges afresh in a throw-away venv and freeze it.
# Then `make test` (the changed lock rebuilds .venv) and commit the lock only if it passes.
lock:
	rm -rf $(LOCK_VENV)
	$(PYTHON) -m venv $(LOCK_VENV)
	$(LOCK_VENV)/bin/python -m pip install --quiet --upgrade pip setuptools
	$(LOCK_VENV)/bin/python -m pip install --quiet -e '.[dev]'
	{ echo "# pip constraints: the exact versions the suite passed with. Written by 'make lock'"; \
	  echo "# ($$($(LOCK_VENV)/bin/python -c 'import platform; print("Python", platform.python_version(), platform.system(), platform.machine())')); docs/install.md."; \
	  $(LOCK_VENV)/bin/python -m pip freeze --all --exclude-editable; } > $(LOCK).tmp
	mv $(LOCK).tmp $(LOCK)
	rm -rf $(LOCK_VENV)

clean:
	rm -rf $(VENV) $(OLDEST_VENV) $(LOCK_VENV) demo-output countermeasures-output
