#!/usr/bin/env bash
# Regenerates docs/cli.md from the tool's own --help texts: bash tools/gen_cli_doc.sh [build/mssplace] > docs/cli.md
set -euo pipefail
BIN=${1:-build/mssplace}
echo "# Command-line reference"; echo
echo "Generated from \`mssplace <command> --help\` (\`bash tools/gen_cli_doc.sh > docs/cli.md\` refreshes it)."; echo
echo '```'; "$BIN" --help; echo '```'
for c in demo synth train describe assemble infer info eval prepare text; do
  echo; echo "## mssplace $c"; echo; echo '```'; "$BIN" "$c" --help 2>&1; echo '```'
done
cat <<'NOTES'

## The infer contract

`mssplace infer --model NAME --weights W.safetensors --input IN.safetensors --output OUT.safetensors`
reads an OpenPlaceRecognition batch dictionary (`images_<cam>` float32 [B, 3, H, W] already
normalised, `masks_<cam>` float32 [B, 1, H, W], `texts_<cam>` float32 [B, D],
`pointclouds_lidar_coords` int32 [N, 4] with `pointclouds_lidar_feats` float32 [N, 1]; every
camera present is used) and writes `final_descriptor` float32 [B, D], computed in eval mode.
Weights use PyTorch's state-dict names and load strictly. On any problem (unknown model, a
missing or unreadable file, a missing or unexpected key, a wrong dtype or shape, weights that do
not fit the model) it exits non-zero with one message naming the file, key or model, and writes
no output. `ctest -R apps/` checks this end to end against PyTorch (tests/apps/infer.test.cpp).
NOTES
