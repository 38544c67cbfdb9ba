#!/usr/bin/env bash
# Installs the peer CKKS libraries for side-by-side timings into virtual
# environments under a cache directory (FLATCRYPT_PEERS_DIR, default
# ${XDG_CACHE_HOME:-$HOME/.cache}/flatcrypt-peers); safe to run again.
# OpenFHE's pip wheel imports only under CPython 3.10 (pyenv can provide it);
# TenSEAL (Microsoft SEAL) takes the default python3.
# Prints the two interpreters as shell assignments:
#   eval "$(benches/peers/setup.sh)"; "$OPENFHE_PY" benches/peers/openfhe_ckks.py
#   "$TENSEAL_PY" benches/peers/tenseal_loop.py 100 per-value   (see README.md)
set -eu
dir=${FLATCRYPT_PEERS_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/flatcrypt-peers}
mkdir -p "$dir"
if [ ! -x "$dir/tenseal/bin/python" ]; then
  python3 -m venv "$dir/tenseal" >&2
  "$dir/tenseal/bin/pip" install -q tenseal==0.3.18 numpy >&2
fi
if [ ! -x "$dir/openfhe/bin/python" ]; then
  py310=""
  for cand in python3.10 "$(pyenv root 2>/dev/null)"/versions/3.10*/bin/python3.10; do
    if "$cand" -c 'import sys; assert sys.version_info[:2] == (3, 10)' >/dev/null 2>&1; then
      py310=$cand
      break
    fi
  done
  if [ -z "$py310" ]; then
    echo "setup.sh: OpenFHE needs CPython 3.10 (e.g. pyenv install 3.10)" >&2
    exit 1
  fi
  "$py310" -m venv "$dir/openfhe" >&2
  "$dir/openfhe/bin/pip" install -q openfhe==1.6.1.0.22.4 numpy >&2
fi
echo "OPENFHE_PY=$dir/openfhe/bin/python"
echo "TENSEAL_PY=$dir/tenseal/bin/python"
