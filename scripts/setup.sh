#!/usr/bin/env bash
# Installs every Debian 12 package the build, the tests and the benchmarks use, then checks
# that each tool and module the tests start really works, naming the package of anything
# missing. Idempotent: apt runs only when a package is missing.
set -euo pipefail

packages=(
  # build
  cmake g++ ninja-build pkg-config git ccache
  libeigen3-dev libmodbus-dev libsqlite3-dev nlohmann-json3-dev
  libboost1.81-dev libboost-url1.81-dev libcli11-dev libfmt-dev libssl-dev uuid-dev
  libcairo2-dev libpango1.0-dev fonts-dejavu-core
  # the fleet's central store: libpq to build against, the server the fleet tests start
  libpq-dev postgresql openssl
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev sqlite3 hyperfine
  clang clang-format libclang-rt-14-dev
  # protocol peers: a third-party Modbus master, a serial line pair, an independent server
  mbpoll socat python3-pymodbus python3-serial python3-serial-asyncio
  # a third-party SCPI client for the supply cage's simulators: PyVISA on its pure-Python backend
  python3-pyvisa python3-pyvisa-py
  # the recipe schema's third-party validator; the PDF's readers
  python3-jsonschema poppler-utils
  # pages in a real browser: headless Chromium driven by Selenium; an 80-column terminal
  chromium chromium-driver python3-selenium tmux
  # the installable program: man page, .deb, and the clean-root check of scripts/fresh-check.sh
  help2man groff-base dpkg-dev file mmdebstrap
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  echo "setup: installing ${missing[*]}" >&2
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends \
    "${missing[@]}"
fi

# What the tests start, tried for real: a package can be installed and still not work (a
# module that needs a package that was only recommended, say).
failed=0
check() {
  local package=$1
  shift
  if ! "$@" >/dev/null 2>&1; then
    echo "setup: '$*' does not work: install the Debian package $package" >&2
    failed=1
  fi
}
# Debian's interpreter: the one the python3-* packages install for, whatever python3 comes
# first on PATH.
py=/usr/bin/python3
check python3 test -x "$py"
check "python3-pymodbus python3-serial python3-serial-asyncio" "$py" -c "import pymodbus.server"
check python3-jsonschema "$py" -c "import jsonschema; jsonschema.Draft202012Validator"
check python3-pymodbus "$py" -c "from pymodbus.client import ModbusTcpClient"
check "python3-pyvisa python3-pyvisa-py" "$py" -c "import pyvisa; pyvisa.ResourceManager('@py')"
check python3-selenium "$py" -c "from selenium.webdriver.chrome.service import Service"
check mbpoll sh -c "command -v mbpoll"
check socat socat -V
check sqlite3 sqlite3 -version
check poppler-utils pdftotext -v
check poppler-utils pdftoppm -v
check chromium /usr/bin/chromium --headless --no-sandbox --disable-gpu --dump-dom about:blank
check chromium-driver /usr/bin/chromedriver --version
check tmux tmux -V
check fonts-dejavu-core test -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf
check help2man help2man --version
check groff-base groff --version
check dpkg-dev dpkg-shlibdeps --version
check cmake cmake --version
check ninja-build ninja --version
check clang-format clang-format --version
check libpq-dev pkg-config --exists libpq
# The fleet tests start their own cluster with Debian's initdb and pg_ctl (as the user
# postgres when run as root), from the newest major version installed.
pg_bin=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -n1)
check postgresql test -x "$pg_bin/initdb"
check postgresql "$pg_bin/initdb" --version
check postgresql "$pg_bin/pg_ctl" --version
check postgresql "$pg_bin/postgres" --version
check postgresql id -u postgres
check openssl openssl version
if [ "$failed" -ne 0 ]; then
  echo "setup: incomplete; see above" >&2
  exit 1
fi
