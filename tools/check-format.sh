#!/usr/bin/env bash
# Style check (docs/CONVENTIONS.md): every tracked C++ source is as clang-format (.clang-format:
# Google, 100 columns, PointerAlignment Left) writes it. Lists the files that are not, with the
# command that fixes them; exits 1 then. CTest `format_check`.
# Usage: tools/check-format.sh [REPO]
set -euo pipefail
repo=${1:-$(cd "$(dirname "$0")/.." && pwd)}
cd "$repo"
command -v clang-format >/dev/null || { echo "check-format: clang-format is not installed (tools/bootstrap.sh installs it)" >&2; exit 2; }
bad=()
while IFS= read -r f; do
  if ! clang-format --dry-run -Werror "$f" >/dev/null 2>&1; then bad+=("$f"); fi
done < <(git ls-files '*.cpp' '*.hpp' 2>/dev/null || find . -name '*.cpp' -o -name '*.hpp')
if [ ${#bad[@]} -gt 0 ]; then
  printf 'check-format: %d file(s) differ from clang-format:\n' "${#bad[@]}"
  printf '  %s\n' "${bad[@]}"
  printf 'fix: clang-format -i %s\n' "${bad[*]}"
  exit 1
fi
echo "check-format: $(git ls-files '*.cpp' '*.hpp' | wc -l) files as clang-format writes them"
