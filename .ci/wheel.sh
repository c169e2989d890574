#!/usr/bin/env bash
# The package as a user installs it, away from this checkout: build its wheel, install it with the
# rl and render extras (pinned by constraints.txt) into a fresh venv in a temporary folder, then
# from an empty folder run the main job's quick variant (pendubot compare --quick) and pendubot
# evaluate of a shipped model found on the documented search path (PENDUBOT_MODELS=<checkout>/models),
# and check both wrote their results.
#
#   bash .ci/wheel.sh          # about 3 min on 2 busy cores (most of it the install)
#
# CI_PYTHON picks the interpreter (default python3); CI_WHEEL_DIR=<dir> keeps the venv and the
# outputs there (created anew) instead of a temporary folder removed at the end.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PYTHON=${CI_PYTHON:-python3}
unset PYTHONPATH PYTHONHOME VIRTUAL_ENV PENDUBOT_DEBUG PENDUBOT_MODELS
export SDL_VIDEODRIVER=dummy SDL_AUDIODRIVER=dummy PYGAME_HIDE_SUPPORT_PROMPT=1

fail() { echo "CI wheel: FAILED: $*" >&2; exit 1; }

if [[ -n ${CI_WHEEL_DIR:-} ]]; then
    WORK=$CI_WHEEL_DIR
    rm -rf "$WORK"
    mkdir -p "$WORK"
else
    WORK=$(mktemp -d)
    trap 'rm -rf "$WORK"' EXIT
fi
case $WORK/ in "$ROOT"/*) fail "the work folder $WORK is inside the checkout";; esac

t0=$SECONDS
echo "CI wheel: fresh venv $WORK/venv ($("$PYTHON" --version 2>&1))"
"$PYTHON" -m venv "$WORK/venv"
PY=$WORK/venv/bin/python
"$PY" -m pip wheel --quiet --no-deps --wheel-dir "$WORK/dist" "$ROOT" || fail "could not build the wheel"
WHEEL=$(ls "$WORK"/dist/pendubot_gym-*.whl)
echo "CI wheel: built $(basename "$WHEEL")"
"$PY" -m pip install --quiet "$WHEEL[rl,render]" -c "$ROOT/constraints.txt" || fail "could not install the wheel"
echo "CI wheel: installed in $((SECONDS - t0)) s"

mkdir "$WORK/empty"
cd "$WORK/empty"
PENDUBOT=$WORK/venv/bin/pendubot
# the package imported is the installed one, not the checkout's
where=$("$PY" -c 'import pendubot_gym, agents; print(pendubot_gym.__file__, agents.__file__)')
case $where in *"$ROOT"*) fail "pendubot_gym is imported from the checkout: $where";; esac

t1=$SECONDS
echo "CI wheel: [1/2] pendubot compare --quick --out $WORK/empty/compare"
"$PENDUBOT" compare --quick --no-progress --out "$WORK/empty/compare" || fail "pendubot compare --quick exited with $?"
[[ -s $WORK/empty/compare/report.md ]] || fail "pendubot compare --quick wrote no report.md"
echo "CI wheel: [1/2] passed in $((SECONDS - t1)) s"

t2=$SECONDS
MODEL=ppo_PendubotSwingUp-v0
echo "CI wheel: [2/2] PENDUBOT_MODELS=$ROOT/models pendubot evaluate $MODEL --episodes 3 --json evaluation.json"
PENDUBOT_MODELS=$ROOT/models "$PENDUBOT" evaluate "$MODEL" --episodes 3 --json evaluation.json >/dev/null \
    || fail "pendubot evaluate $MODEL exited with $?"
"$PY" - <<'EOF' || fail "pendubot evaluate wrote no usable evaluation.json"
import json
report = json.load(open("evaluation.json"))
assert report["episodes"] == 3 and report["env_id"] == "pendubot_gym/PendubotSwingUp-v0", report
print(f"CI wheel: {report['policy']}: {report['successes']}/{report['episodes']} episodes succeed")
EOF
echo "CI wheel: [2/2] passed in $((SECONDS - t2)) s; total $((SECONDS - t0)) s"
