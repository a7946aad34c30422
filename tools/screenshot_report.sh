#!/usr/bin/env bash
# Screenshot an HTML report in headless Chromium (Debian's `chromium` package), to look at it.
#   tools/screenshot_report.sh out/reports/rig_4mms_8bar.html out/reports/rig_4mms_8bar.png [WIDTH,HEIGHT]
# Exits 3 when no chromium is installed (apt-get install -y chromium).
set -euo pipefail
html=$(realpath "$1"); png=$2; size=${3:-1400,2000}
browser=$(command -v chromium || command -v chromium-browser || true)
[ -n "$browser" ] || { echo "no chromium: apt-get install -y chromium" >&2; exit 3; }
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
"$browser" --headless --no-sandbox --disable-gpu --disable-background-networking --disable-component-update \
  --disable-sync --no-first-run --user-data-dir="$profile" --hide-scrollbars --screenshot="$png" \
  --window-size="$size" "file://$html" >/dev/null 2>&1
[ -s "$png" ] || { echo "no screenshot written" >&2; exit 1; }
echo "$png"
