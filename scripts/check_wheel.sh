#!/usr/bin/env bash
# The wheel as a user gets it: build the sdist and, from it, the wheel (`python -m build`, in an
# isolated build environment), `twine check` both, list the wheel's data files (MJCF, grasp
# codebooks, checkpoints), install the wheel alone with torch into a fresh virtual environment
# and, from a temporary directory outside the source tree (so that nothing is imported from it),
# run `tactile-explore --help`, a short `tactile-explore` run, and make, reset and step every
# registered env id and load and run every shipped checkpoint.
#
#   bash scripts/check_wheel.sh            # PYTHON=python3.12 bash scripts/check_wheel.sh
#
# torch is `torch==2.13.0` as in the README's Quickstart: which build that gives depends on the
# index (CI's machines give the CPU build; with the default PyPI index on Linux, the CUDA build:
# set PIP_INDEX_URL / PIP_EXTRA_INDEX_URL for the CPU one). pip's cache is used as usual.
# Everything is made in one temporary directory, removed at the end (KEEP=1 keeps it).
set -euo pipefail

SRC="$(cd "$(dirname "$0")/.." && pwd)"
PYTHON="${PYTHON:-python3}"
WORK="$(mktemp -d "${TMPDIR:-/tmp}/check_wheel.XXXXXX")"
if [ "${KEEP:-0}" = 1 ]; then
  echo "check_wheel: working directory $WORK (kept)"
else
  trap 'rm -rf "$WORK"' EXIT
fi
export PIP_DISABLE_PIP_VERSION_CHECK=1
t0=$SECONDS
step() { echo "check_wheel: [$((SECONDS - t0)) s] $*"; }

step "build and twine in their own venv"
"$PYTHON" -m venv "$WORK/tools"
"$WORK/tools/bin/pip" install -q build twine

step "python -m build (sdist, then the wheel from the sdist)"
"$WORK/tools/bin/python" -m build --outdir "$WORK/dist" "$SRC" >"$WORK/build.log" 2>&1 || {
  cat "$WORK/build.log"
  exit 1
}
# setuptools's warnings are shown, not fatal: a newer setuptools in the isolated build
# environment may deprecate something without the package being wrong.
if grep -E "^ *(WARNING|SetuptoolsDeprecationWarning)" "$WORK/build.log"; then
  echo "check_wheel: the build printed the setuptools warnings above"
fi
"$WORK/tools/bin/twine" check --strict "$WORK"/dist/*
WHEEL="$(ls "$WORK"/dist/*.whl)"
step "built $(basename "$WHEEL") ($(du -h "$WHEEL" | cut -f1))"

# The data the package needs at run time, inside the wheel (tactile_envs.assets = assets/).
"$WORK/tools/bin/python" -m zipfile -l "$WHEEL" >"$WORK/wheel.txt"
grep -E "tactile_envs/assets/|tactile_scripts/configs/" "$WORK/wheel.txt"
(cd "$SRC/assets" && find . -type f \( -name '*.xml' -o -name '*.npz' -o -name '*.zip' \
  -o -name '*.json' \) | sed 's|^\./||') | while read -r f; do
  grep -q "tactile_envs/assets/$f" "$WORK/wheel.txt" || {
    echo "check_wheel: assets/$f is not in the wheel"
    exit 1
  }
done

step "fresh venv: pip install torch==2.13.0 $(basename "$WHEEL")"
"$PYTHON" -m venv "$WORK/venv"
"$WORK/venv/bin/pip" install -q torch==2.13.0 "$WHEEL"
"$WORK/venv/bin/pip" check

# Outside the source tree: the installed package only.
mkdir -p "$WORK/run"
cd "$WORK/run"
export MUJOCO_GL="${MUJOCO_GL:-egl}"
BIN="$WORK/venv/bin"

step "tactile-explore --help"
"$BIN/tactile-explore" --help >/dev/null
step "tactile-explore: 2 touches on the duck, R=16 K=16"
"$BIN/tactile-explore" --budget 2 --R 16 --K 16 --policy multi_fidelity --policy random \
  --no-progress --out "$WORK/run/explore"
test -s "$WORK/run/explore/explore_results.csv"
test -n "$(ls "$WORK"/run/explore/*.png)"

step "every env id and every shipped checkpoint"
"$BIN/python" - "$SRC" <<'EOF'
import json
import sys
import time
import warnings
from pathlib import Path

import gymnasium as gym

import policies
import tactile_envs
from tactile_envs._paths import assets_dir

src = Path(sys.argv[1]).resolve()
for module in (tactile_envs, policies):
    path = Path(module.__file__).resolve()
    assert src not in path.parents, f"{module.__name__} imported from the source tree: {path}"
assets = assets_dir().resolve()
assert src not in assets.parents, f"assets found in the source tree: {assets}"
print(f"tactile_envs {tactile_envs.__version__} from {Path(tactile_envs.__file__).parent}")

# Small settings per env (every version of it): every registered id must have an entry.
SMALL = {
    "TactileExploration": {"R": 16, "K": 16, "touch_budget": 2},
    "TaskGrasp": {},
    "TouchThenGrasp": {"K": 16, "touch_budget": 2},
}
# Gymnasium's "out of date" warning of the older ids, and the package's own, are expected here.
warnings.simplefilter("ignore", DeprecationWarning)
for env_id in tactile_envs.ENV_IDS:
    name = env_id.rsplit("-v", 1)[0]
    assert name in SMALL, f"{env_id}: no small settings for {name!r} in check_wheel.sh"
    t = time.perf_counter()
    env = gym.make(env_id, **SMALL[name])
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs), env_id
    env.action_space.seed(0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    env.close()
    print(f"{env_id}: make, reset, step ok, reward {float(reward):.3f} "
          f"({time.perf_counter() - t:.1f} s)")

checkpoints = sorted((assets / "checkpoints").glob("*.zip"))
assert checkpoints, f"no checkpoints in {assets / 'checkpoints'}"
for path in checkpoints:
    t = time.perf_counter()
    manifest = json.loads(path.with_suffix(".json").read_text())
    kwargs = dict(manifest.get("env_kwargs") or {})
    if manifest["env_id"].startswith("TactileExploration-"):
        kwargs.update(object="duck", randomize_pose=False, **SMALL["TactileExploration"])
    env = gym.make(manifest["env_id"], **kwargs)
    policy = policies.make_policy(f"learned:{path}", env)  # checks the manifest's SHA-256
    obs, info = env.reset(seed=0)
    action = policy.act(obs)
    assert env.action_space.contains(action), (path.name, action)
    obs, reward, terminated, truncated, info = env.step(action)
    env.close()
    print(f"{path.name} ({manifest['algo']}, {manifest['env_id']}): loaded, acted, stepped "
          f"({time.perf_counter() - t:.1f} s)")
EOF

echo "check_wheel: PASS: $(basename "$WHEEL") builds, passes twine check, installs into a fresh" \
  "venv and runs outside the source tree ($((SECONDS - t0)) s)"
