#!/usr/bin/env bash
# Rerun the test suite against the newest releases of everything sos_sim depends on, so that
# drift (a new numpy, cvxpy, pytest, ...) is seen here before a user sees it.
#
#   scripts/test_newest.sh [--tested] [--keep] [--python PY] [-- PYTEST_ARGS...]
#
# Makes a fresh virtual environment in a temporary directory, upgrades pip, installs a copy of
# this checkout with the test, exact, dask and plot extras (newest releases, no constraints),
# prints the versions of the key packages next to those of constraints/tested.txt (the last
# green run), marking those that differ, then runs README's test command (python -m pytest)
# and exits with its exit code.
#
#   --tested       install with -c constraints/tested.txt instead: reproduce the last green run
#   --keep         keep the temporary directory (venv and source copy) and print its path
#   --python PY    the interpreter that makes the venv (default: $PYTHON, else python, else python3)
#   -- ARGS        passed on to pytest (e.g. -- -x tests/exact)
#
# Exit code: pytest's; 2 for a usage error; pip's (or another step's) if the setup fails.
# Works from any directory; the checkout itself is only read (the copy is what gets built).
set -euo pipefail

usage() { sed -n '2,19p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
CONSTRAINTS="$ROOT/constraints/tested.txt"
EXTRAS="test,exact,dask,plot"
KEY_PACKAGES=(cvxpy clarabel scs numpy scipy sympy pytest hypothesis python-flint)
MODE=newest
KEEP=0
PY_CMD="${PYTHON:-$(command -v python >/dev/null 2>&1 && echo python || echo python3)}"
PYTEST_ARGS=()

while (($#)); do
    case "$1" in
        --tested) MODE=tested ;;
        --keep) KEEP=1 ;;
        --python)
            [[ $# -ge 2 ]] || { echo "error: --python needs an interpreter" >&2; exit 2; }
            PY_CMD="$2"; shift ;;
        --python=*) PY_CMD="${1#--python=}" ;;
        -h|--help) usage; exit 0 ;;
        --) shift; PYTEST_ARGS=("$@"); break ;;
        *) echo "error: unknown argument '$1' (see --help)" >&2; exit 2 ;;
    esac
    shift
done

[[ -f "$ROOT/pyproject.toml" ]] || { echo "error: no pyproject.toml in $ROOT" >&2; exit 2; }
if [[ $MODE == tested && ! -f "$CONSTRAINTS" ]]; then
    echo "error: --tested needs $CONSTRAINTS" >&2
    exit 2
fi
command -v "$PY_CMD" >/dev/null 2>&1 || { echo "error: no interpreter '$PY_CMD'" >&2; exit 2; }

WORK="$(mktemp -d "${TMPDIR:-/tmp}/sos_sim_newest.XXXXXX")"
cleanup() {
    if ((KEEP)); then
        echo "kept: $WORK (venv: $WORK/venv, source copy: $WORK/src)" >&2
    else
        rm -rf "$WORK"
    fi
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# Nothing from the caller's environment may leak into the fresh install or the test run.
unset PYTHONPATH PYTHONHOME PIP_CONSTRAINT PIP_REQUIREMENT VIRTUAL_ENV
export PYTHONNOUSERSITE=1 PIP_DISABLE_PIP_VERSION_CHECK=1

echo "== $MODE: fresh venv in $WORK"
"$PY_CMD" -m venv "$WORK/venv"
PY="$WORK/venv/bin/python"
export VIRTUAL_ENV="$WORK/venv" PATH="$WORK/venv/bin:$PATH"
"$PY" -m pip install --quiet --upgrade pip

# Build from a copy so that the checkout gets no build/ or egg-info (and stays as it is).
mkdir "$WORK/src"
tar -C "$ROOT" --exclude-vcs --exclude='./build' --exclude='./dist' --exclude='*.egg-info' \
    --exclude='__pycache__' --exclude='.pytest_cache' --exclude='.hypothesis' \
    --exclude='./.venv*' --exclude='./venv' -cf - . | tar -C "$WORK/src" -xf -

INSTALL=("$PY" -m pip install --quiet "$WORK/src[$EXTRAS]")
if [[ $MODE == tested ]]; then
    INSTALL+=(-c "$CONSTRAINTS")
    echo "== installing .[$EXTRAS] with -c constraints/tested.txt"
else
    echo "== installing .[$EXTRAS] with the newest releases (no constraints)"
fi
"${INSTALL[@]}"
"$PY" -m pip check || echo "warning: pip check found inconsistent requirements (above)" >&2

echo "== versions ($("$PY" -c 'import platform; print("Python", platform.python_version())'))"
"$PY" - "$CONSTRAINTS" "${KEY_PACKAGES[@]}" <<'EOF'
import importlib.metadata as md
import re
import sys
from pathlib import Path

def canon(name):
    return re.sub(r"[-_.]+", "-", name).lower()

path = Path(sys.argv[1])
tested = {}
if path.is_file():
    for line in path.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if "==" in line:
            name, version = line.split("==", 1)
            tested[canon(name)] = version.strip()
else:
    print(f"(no {path}: nothing to compare with)")

installed = {canon(d.metadata["Name"]): d.version for d in md.distributions()}
print(f"  {'package':<14} {'installed':<16} {'tested':<16}")
for name in sys.argv[2:]:
    now, then = installed.get(canon(name), "-"), tested.get(canon(name), "-")
    mark = "  <- differs" if now != then else ""
    print(f"  {name:<14} {now:<16} {then:<16}{mark}")
if tested:
    differ = sorted(n for n, v in tested.items() if installed.get(n, v) != v)
    missing = sorted(n for n in tested if n not in installed)
    print(f"  {len(differ)} of the {len(tested)} pinned packages differ"
          + (f": {', '.join(differ)}" if differ else "")
          + (f"; not installed: {', '.join(missing)}" if missing else ""))
EOF

echo "== python -m pytest ${PYTEST_ARGS[*]:-}"
cd "$WORK/src"
rc=0
"$PY" -m pytest ${PYTEST_ARGS[@]+"${PYTEST_ARGS[@]}"} || rc=$?
echo "== pytest exited with $rc ($MODE releases)"
exit "$rc"
