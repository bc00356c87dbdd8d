#!/usr/bin/env bash
# Create one virtual environment per Python peer (PyPolo 0.0.3, SGP-Tools 2.0.7) under
# target/peers/<peer>/venv and install the pinned requirements of
# benchmarks/peers/<peer>/requirements.txt into it; `pmcts` makes the environment of pmcts's
# own harness and of the report: its requirements, then the Python package built from this
# checkout (a release build of the extension through pip and maturin).
#
# Usage:  bash benchmarks/peers/setup.sh [peer ...]      (default: pypolo sgptools pmcts)
# Env:    PYTHON=python3   interpreter used to create the venvs
#         FRESH=1          delete an existing venv first
#         NICE=10          niceness of the installs (the machine is shared)
#
# Per peer it prints the wall time of venv creation + install, the venv's size (du -sh),
# the size of the biggest packages (torch, nvidia/*, tensorflow), and the result of an import
# check. Logs: target/peers/<peer>/install.log; exact resolved versions:
# target/peers/<peer>/requirements.lock.txt (pip freeze --all). Runs no benchmark.
set -u -o pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
PYTHON="${PYTHON:-python3}"
NICE="${NICE:-10}"
peers=("$@")
[ ${#peers[@]} -eq 0 ] && peers=(pypolo sgptools pmcts)

echo "host python: $("$PYTHON" --version 2>&1) ($(command -v "$PYTHON"))"
echo "pip: $("$PYTHON" -m pip --version 2>&1)"
echo "disk before: $(df -h "$root" | awk 'NR==2{print $4" free of "$2}')"

import_check() {
    local peer="$1" py="$2"
    case "$peer" in
        pypolo)
            "$py" -c "import pypolo, torch, numpy; print('pypolo', pypolo.__version__, '| torch', torch.__version__, '| cuda available', torch.cuda.is_available(), '| numpy', numpy.__version__)" ;;
        sgptools)
            TF_CPP_MIN_LOG_LEVEL=2 TF_ENABLE_ONEDNN_OPTS=0 "$py" -c "import sgptools, tensorflow as tf, gpflow, tensorflow_probability as tfp, numpy; print('sgptools', sgptools.__version__, '| tensorflow', tf.__version__, '| gpflow', gpflow.__version__, '| tfp', tfp.__version__, '| numpy', numpy.__version__)" ;;
        pmcts)
            "$py" -c "import pmcts, numpy, matplotlib; print('pmcts', pmcts.__version__, '| numpy', numpy.__version__, '| matplotlib', matplotlib.__version__)" ;;
        *)  echo "no import check for $peer"; return 1 ;;
    esac
}

status=0
summary=()
for peer in "${peers[@]}"; do
    req="$here/$peer/requirements.txt"
    out="$root/target/peers/$peer"
    venv="$out/venv"
    log="$out/install.log"
    mkdir -p "$out"
    echo
    echo "=== $peer: $req -> $venv"
    if [ ! -f "$req" ]; then
        echo "missing $req"; status=1; summary+=("$peer: missing requirements.txt"); continue
    fi
    [ "${FRESH:-0}" = 1 ] && rm -rf "$venv"
    t0=$(date +%s.%N)
    ok=1
    {
        echo "# $(date -u +%FT%TZ) setup.sh $peer"
        nice -n "$NICE" "$PYTHON" -m venv "$venv" &&
        nice -n "$NICE" "$venv/bin/python" -m pip install --no-input --progress-bar off -r "$req" &&
        if [ "$peer" = pmcts ]; then
            nice -n "$NICE" "$venv/bin/python" -m pip install --no-input --progress-bar off "$root/python"
        fi
    } >"$log" 2>&1 || ok=0
    t1=$(date +%s.%N)
    secs=$(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.0f", b-a}')
    size=$(du -sh "$venv" 2>/dev/null | cut -f1)
    echo "wall time (venv + install): ${secs} s"
    echo "venv size (du -sh): ${size:-?}"
    sp=$(ls -d "$venv"/lib/python3*/site-packages 2>/dev/null | head -1)
    for big in torch nvidia tensorflow; do
        [ -n "$sp" ] && [ -d "$sp/$big" ] && echo "  $big/: $(du -sh "$sp/$big" | cut -f1)"
    done
    if [ -n "$sp" ] && [ -d "$sp/nvidia" ]; then
        for d in "$sp"/nvidia/*/; do echo "    nvidia/$(basename "$d"): $(du -sh "$d" | cut -f1)"; done
    fi
    echo "  downloaded wheels > 10 MB:"
    grep -E '^\s*Downloading .*\(([0-9.]+) MB\)' "$log" | awk '{ s=$0; sub(/.*\(/,"",s); sub(/ MB\)/,"",s); if (s+0 > 10) print "    " $2 " (" s " MB)" }'
    if [ $ok = 1 ]; then
        "$venv/bin/python" -m pip freeze --all >"$out/requirements.lock.txt" 2>>"$log"
        if chk=$(import_check "$peer" "$venv/bin/python" 2>&1); then
            echo "import check: OK: $(echo "$chk" | tail -1)"
            summary+=("$peer: OK ${secs} s, ${size}")
        else
            echo "import check: FAILED"; echo "$chk" | tail -20
            status=1; summary+=("$peer: installed (${secs} s, ${size}) but import FAILED")
        fi
    else
        echo "install FAILED; last lines of $log:"; tail -25 "$log"
        status=1; summary+=("$peer: install FAILED after ${secs} s")
    fi
done

echo
echo "disk after: $(df -h "$root" | awk 'NR==2{print $4" free of "$2}')"
echo "=== summary"
printf '%s\n' "${summary[@]}"
exit $status
