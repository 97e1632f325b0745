#!/usr/bin/env bash
# Regenerate docs/mission-wall.png: a headless Rerun viewer (software Vulkan), the mission streamed
# live to it up to t = 13 s (set-stand on the wall), then a screenshot.
# Needs: apt-get install mesa-vulkan-drivers libvulkan1; scripts/setup-venv.sh; a release build.
set -euo pipefail
cd "$(dirname "$0")/.."
port=${PORT:-9915}
bin=$(find .venv -path "*rerun_sdk/rerun_cli/rerun" -type f | head -1)
VK_ICD_FILENAMES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json \
    "$bin" --headless --renderer vulkan --bind 127.0.0.1 --port "$port" --window-size 1600x900 >/dev/null 2>&1 &
viewer=$!
trap 'kill $viewer 2>/dev/null || true' EXIT
sleep 4
./dfav run --duration "${DURATION:-13}" --live-every 5 --out "$(mktemp -d)" --connect "rerun+http://127.0.0.1:$port/proxy"
sleep 5
.venv/bin/python - "$port" "${OUT:-docs/mission-wall.png}" <<'PY'
import os, sys
import rerun.experimental as e
e.ViewerClient.connect(f"rerun+http://127.0.0.1:{sys.argv[1]}/proxy").save_screenshot(os.path.abspath(sys.argv[2]))
PY
