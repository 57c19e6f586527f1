#!/usr/bin/env bash
# The installed distribution keeps every command: build the wheel, install it (not
# editable, with its extras) into a new venv, and from an empty folder outside the
# repository run a case by name with a VTU export, animate it and draw a probe plot.
# A short run (2 ms of the slider-crank); its first run compiles the scene's
# equations in the new venv (numba's cache starts empty there).
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$PWD
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1} OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
start=$SECONDS
python3 -m venv "$work/venv"
pip() { "$work/venv/bin/python" -m pip -q "$@" >>"$work/pip.log" 2>&1 || { cat "$work/pip.log"; exit 1; }; }
# from a copy of the files git knows (no stale build/ of an earlier build in the wheel)
mkdir "$work/src"
git -C "$repo" ls-files -z -c -o --exclude-standard | (cd "$repo" && xargs -0 cp --parents -t "$work/src")
pip wheel --no-deps -w "$work/dist" "$work/src"
wheel=$(ls "$work"/dist/flexdae-*.whl)
pip install "$wheel[all]"
echo "wheel check: built and installed $(basename "$wheel") in $((SECONDS - start)) s"
mkdir "$work/elsewhere" && cd "$work/elsewhere"
fx="$work/venv/bin/flexdae"
"$work/venv/bin/python" - <<'EOF'
import flexdae, flexdae.cases, flexdae.viz
for m in (flexdae, flexdae.cases, flexdae.viz):
    assert "site-packages" in m.__file__, f"{m.__name__} from {m.__file__}, not the wheel"
EOF
"$fx" run slider-crank --set t_end=2e-3 --set dt_out=1e-4 --export vtu --out run >run.log
"$fx" animate run --out run/anim.gif --size 320x240 >>run.log
"$fx" plot run/probes.csv --probe mid_y_local --out mid.png >>run.log
echo "wheel check: the run, its animation and plot took $((SECONDS - start)) s so far"
"$fx" study --help >/dev/null
test -s run/anim.gif && test -s mid.png && test -s run/motion.pvd
echo "wheel check: flexdae run, animate, plot and study from $(pwd) passed"
