#!/usr/bin/env bash
# Regenerates docs/cli.md from the tool's own --help texts: bash tools/gen_cli_doc.sh [build/mssplace] > docs/cli.md
set -euo pipefail
BIN=${1:-build/mssplace}
echo "# Command-line reference"; echo
echo "Generated from \`mssplace <command> --help\` (\`bash tools/gen_cli_doc.sh > docs/cli.md\` refreshes it)."; echo
echo '```'; "$BIN" --help; echo '```'
for c in demo synth train assemble infer eval prepare text; do
  echo; echo "## mssplace $c"; echo; echo '```'; "$BIN" "$c" --help 2>&1; echo '```'
done
