#!/bin/sh
# Every kind of hdhils report made on the embedded vehicle and the shipped examples, and a
# screenshot of each in headless Chromium (Debian's package `chromium`), to look at them as an
# approval engineer would (issue #29): captions under the figures, every line visible, the
# warnings a run printed on the page.   Usage: tools/report_screenshots.sh OUT_DIR
set -eu
out=${1:?usage: tools/report_screenshots.sh OUT_DIR}
root=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$out"
cd "$out"
ex="$root/examples"
run() { "$@" > /dev/null 2>&1 || [ $? -eq 3 ]; }  # exit 3: a verdict that is not PASS, still a report
run hdhils fuel-economy --report fuel-economy
run hdhils fuel-economy series --report fuel-economy-series
run hdhils emission-cycle -o cycle.csv --report emission-cycle
run hdhils emission-validate "$ex/emissions/cycle.csv" "$ex/emissions/bench.mf4" --vehicle parallel \
    --emissions "$ex/emissions/masses.csv" --report emission-validate
run hdhils verify --one-heap "$ex/verification/one_heap.csv" --full "$ex/verification/full.csv" --max-lag-s 0.5 \
    --report verify
run hdhils components engine --torque "$ex/components/engine_torque.csv" --friction \
    "$ex/components/engine_friction.csv" --fuel "$ex/components/engine_fuel.csv" --idle-rpm 600 --density-15 0.835 \
    --zero-speed-row -o engine.toml --report components-engine
run hdhils components motor "$ex/components/motor.csv" --max-speed-rpm 9000 -o motor.toml --report components-motor
run hdhils components battery "$ex/components/battery.csv" --capacity-ah 6 --hour-rate 3 --chemistry nimh \
    --v-min 9 --v-max 13 --units 25 --connection-resistance-ohm 0.0002 -o battery.toml --report components-battery
for report in */index.html; do
    name=$(dirname "$report")
    chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking \
        --disable-component-update --disable-sync --user-data-dir="$(mktemp -d)" --hide-scrollbars \
        --window-size=1280,6000 --screenshot="$PWD/$name.png" "file://$PWD/$report" > /dev/null 2>&1
    echo "$name.png"
done
