# Sourced by scripts/demo and scripts/test: make .venv if missing and install
# the project into it (idempotent; pip does nothing when all is in place).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PY="${PYTHON:-python3}"
# iproute2 (`ip`): tests/test_netns.py puts the vehicles and the planner on two
# network namespaces joined by a veth pair. Debian package, only when missing.
if ! command -v ip >/dev/null 2>&1 && [ ! -x /usr/sbin/ip ] && [ ! -x /sbin/ip ] \
        && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "bootstrap: installing iproute2"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q iproute2 >/dev/null 2>&1 \
        || { apt-get update -q >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -q iproute2 >/dev/null; }
fi
if [ ! -x .venv/bin/python ]; then
    echo "bootstrap: creating .venv with $($PY --version)"
    "$PY" -m venv .venv
fi
STAMP=.venv/.mavcoop-installed
if [ ! -f "$STAMP" ] || [ pyproject.toml -nt "$STAMP" ]; then
    echo "bootstrap: installing mavcoop and its dependencies into .venv"
    .venv/bin/python -m pip install -q --disable-pip-version-check -e ".[test]"
    echo "bootstrap: installing MAVProxy (without its map/camera dependencies, see pyproject.toml)"
    .venv/bin/python -m pip install -q --disable-pip-version-check --no-deps "MAVProxy==1.8.75"
    touch "$STAMP"
else
    echo "bootstrap: .venv is up to date"
fi
source "$ROOT/scripts/_browser.sh"   # Debian's chromium for the browser test, when missing
export PATH="$ROOT/.venv/bin:$PATH"
