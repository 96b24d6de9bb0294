# Sourced by the sweep tests: fresh_work_dir DIR empties DIR for a new run of the test, and
# refuses a DIR that a sweep test did not make (a mistyped argument such as /usr/bin/python3 or
# $HOME would otherwise be removed). A test's directory carries the marker .sdv-sweep-test.
fresh_work_dir() {
  local dir=${1:?fresh_work_dir: no directory given}
  # ctest's own directories (beside a CTestTestfile.cmake) are accepted without the marker, so that
  # build trees from before it keep working.
  if [ -e "$dir" ] && [ ! -f "$dir/.sdv-sweep-test" ] && [ ! -f "$(dirname "$dir")/CTestTestfile.cmake" ] &&
     [ -n "$(ls -A "$dir" 2>/dev/null || echo x)" ]; then
    echo "$(basename "$0"): refusing to empty $dir: it exists, is not empty and was not made by a sweep test (no $dir/.sdv-sweep-test); give a new directory" >&2
    exit 2
  fi
  rm -rf "$dir"
  mkdir -p "$dir"
  : > "$dir/.sdv-sweep-test"
}
