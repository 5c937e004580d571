#!/usr/bin/env bash
# Style check (docs/CONVENTIONS.md): every tracked C++ source is as clang-format (.clang-format:
# Google, 100 columns, PointerAlignment Left) writes it. Lists the files that are not, with the
# command that fixes them; exits 1 then. CTest `format_check`.
# Usage: tools/check-format.sh [REPO]
set -euo pipefail
repo=${1:-$(cd "$(dirname "$0")/.." && pwd)}
cd "$repo"
command -v clang-format >/dev/null || { echo "check-format: clang-format is not installed (tools/bootstrap.sh installs it)" >&2; exit 2; }
files=()
while IFS= read -r f; do files+=("$f"); done < <(git ls-files '*.cpp' '*.hpp' 2>/dev/null ||
                                                 find . -name '*.cpp' -o -name '*.hpp')
# One clang-format for all files (a process per file took ~50 s of CI); only if some differ, one
# per file to name them.
bad=()
if ! clang-format --dry-run -Werror "${files[@]}" >/dev/null 2>&1; then
  for f in "${files[@]}"; do
    if ! clang-format --dry-run -Werror "$f" >/dev/null 2>&1; then bad+=("$f"); fi
  done
  # clang-format failed as a whole but no file alone: say so rather than pass.
  [ ${#bad[@]} -gt 0 ] || { echo "check-format: clang-format failed on the whole set" >&2; exit 2; }
fi
if [ ${#bad[@]} -gt 0 ]; then
  printf 'check-format: %d file(s) differ from clang-format:\n' "${#bad[@]}"
  printf '  %s\n' "${bad[@]}"
  printf 'fix: clang-format -i %s\n' "${bad[*]}"
  exit 1
fi
echo "check-format: ${#files[@]} files as clang-format writes them"
