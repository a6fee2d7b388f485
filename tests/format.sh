#!/bin/bash
# Fails when a C++ file does not follow .clang-format (clang-format 14, Debian's
# clang-format package; scripts/packages.txt installs it).  Fix with
#   clang-format -i $(find src include tests bench scripts -name '*.cpp' -o -name '*.h')
root=${1:-$(cd "$(dirname "$0")/.." && pwd)}
cd "$root" || exit 2
cf=$(command -v clang-format || command -v clang-format-14) || { echo "format: clang-format not installed"; exit 1; }
mapfile -t files < <(find src include tests bench scripts -name '*.cpp' -o -name '*.h' | sort)
((${#files[@]})) || { echo "format: no C++ files found under $root"; exit 1; }
bad=()
for f in "${files[@]}"; do
  "$cf" --style=file --dry-run --Werror "$f" >/dev/null 2>&1 || bad+=("$f")
done
if ((${#bad[@]})); then
  printf 'format: not clang-formatted: %s\n' "${bad[@]}"
  echo "1 failed"; exit 1
fi
echo "format: ${#files[@]} files follow .clang-format"
