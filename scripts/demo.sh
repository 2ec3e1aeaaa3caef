#!/usr/bin/env bash
# Set up the environment (as scripts/test.sh does) and run the main job:
# train + evaluate a small agent on the default env and write a report to demo_out/.
#
#   bash scripts/demo.sh [extra arguments for `hsv-gym demo`]
#
# Until the `demo` command exists, this falls back to `hsv-gym modes --json` (the
# structural natural frequencies of the paper configuration) and says so.
set -euo pipefail

# shellcheck source=scripts/test.sh
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/test.sh"
hsv_gym_setup
# the main job trains with TensorBoard logs: make sure the 'train' extra is there too
python -c 'import tensorboard' 2>/dev/null || python -m pip install -q 'tensorboard>=2.12' \
    || echo "note: tensorboard unavailable; training runs without TensorBoard logs" >&2

if python -c 'import importlib.util, sys; sys.exit(importlib.util.find_spec("hsv_gym.cli.demo") is None)'; then
    exec hsv-gym demo --out demo_out --force "$@"
fi

echo "note: the 'hsv-gym demo' command (train + evaluate + report) is not available yet;" >&2
echo "note: running 'hsv-gym modes --json' instead (also written to demo_out/modes.json)" >&2
mkdir -p demo_out
hsv-gym modes --json | tee demo_out/modes.json
