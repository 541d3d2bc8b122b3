#!/usr/bin/env bash
# Builds the ualfd wheel in a fresh venv (pip install ./python: maturin,
# PyO3, numpy) and runs its pytest suite against mdn-train. Usage, from
# anywhere: python/run.sh [pytest args]. The venv is target/python-venv.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/python-venv
rm -rf "$venv"
python3 -m venv "$venv"
"$venv/bin/pip" install -q --upgrade pip
"$venv/bin/pip" install -q "./python[test]"
"$venv/bin/python" -c 'import ualfd; print("ualfd", ualfd.__version__, "from", ualfd.__file__)'
# The tests compare with mdn-train: built here, not from inside pytest.
cargo build -q -p mdn-train
export MDN_TRAIN="$PWD/target/debug/mdn-train"
# Run from outside python/ so the installed package, not the source folder, is imported.
cd target
"python-venv/bin/python" -m pytest -q ../python/tests "$@" </dev/null
