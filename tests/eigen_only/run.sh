#!/usr/bin/env bash
# The library with Eigen alone: configures sdv with every optional dependency switched off (HDF5,
# MuJoCo, oneDNN; no tests or benchmarks), builds the programs (and the Python module where pybind11
# is there), checks that none of them links an optional library, compiles each header on its own
# and the README's example, runs the main job (the Pendulum quickstart, end to end, on a small
# budget) and sdv_train, and checks that what needs a missing dependency fails with a clear message
# (exit code 2 from the programs, sdv.InvalidArgument from Python).
#
#   bash tests/eigen_only/run.sh SOURCE_DIR WORK_DIR [CCACHE]
set -euo pipefail
src=$1
work=$2
launcher=()
[[ -n "${3:-}" ]] && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER="$3")
rm -rf "$work"
mkdir -p "$work"
fail() { echo "eigen_only: FAIL: $*" >&2; exit 1; }

cmake -S "$src" -B "$work/build" -DCMAKE_BUILD_TYPE=Release -DSDV_WITH_HDF5=OFF -DSDV_WITH_MUJOCO=OFF \
  -DSDV_WITH_DNNL=OFF -DSDV_BUILD_TESTS=OFF -DSDV_BUILD_BENCHMARKS=OFF \
  "${launcher[@]}" > "$work/configure.log" 2>&1 || { cat "$work/configure.log"; fail "configure"; }
# The Python module too where pybind11 and NumPy are there (python/CMakeLists.txt detects them).
targets=(sdv_quickstart sdv_train sdv_make_dataset sdv_toy)
python_module=0
build_targets=$(cmake --build "$work/build" --target help)  # (not piped into grep -q: SIGPIPE under pipefail)
if grep -q '\bsdv_python\b' <<< "$build_targets"; then targets+=(sdv_python); python_module=1; fi
t0=$SECONDS
cmake --build "$work/build" -j"${JOBS:-2}" --target "${targets[@]}" \
  > "$work/build.log" 2>&1 || { tail -50 "$work/build.log"; fail "build"; }
echo "eigen_only: built ${targets[*]} in $((SECONDS - t0))s"
bin=$work/build/examples
# The compiler the build uses, for the header checks below.
cxx=$(sed -n 's/^CMAKE_CXX_COMPILER:[A-Z]*=//p' "$work/build/CMakeCache.txt")
eigen_inc=${EIGEN3_INCLUDE_DIR:-/usr/include/eigen3}

# No optional library linked, and the programs say so.
for p in sdv_quickstart sdv_train sdv_make_dataset sdv_toy; do
  libs=$(ldd "$bin/$p")
  if grep -Eiq 'hdf5|mujoco|dnnl|python' <<< "$libs"; then
    fail "$p links an optional library:"$'\n'"$libs"
  fi
done
if [[ $python_module == 1 ]]; then
  for so in "$work"/build/python/sdv*.so; do
    ! ldd "$so" | grep -Eiq 'hdf5|mujoco|dnnl' || fail "$so links an optional library"
  done
fi
"$bin/sdv_train" --version
"$bin/sdv_train" --help > "$work/help.txt"
grep -q "this build: backend eigen (built without oneDNN)" "$work/help.txt" || fail "--help should list the eigen backend only: $(grep -- '--backend' "$work/help.txt")"

# Every header that needs Eigen alone compiles on its own (includes what it uses), the umbrella
# sdv/sdv.hpp among them.
hdr_fail=$(cd "$src/include" && find sdv -name '*.hpp' | grep -v -e '/dnnl_matmul\.hpp$' -e '/mujoco' -e 'hdf5\.hpp$' | sort |
  CXX=$cxx EIGEN_INC=$eigen_inc xargs -P"${JOBS:-2}" -I{} sh -c 'echo "#include <{}>" | "$CXX" -std=c++20 -fsyntax-only -x c++ -I . -I "$EIGEN_INC" - >/dev/null 2>&1 || echo {}')
[[ -z "$hdr_fail" ]] || fail "headers that do not compile on their own: $hdr_fail"
echo "eigen_only: headers compile on their own"

# The README's example program ("Use it from your code") compiles against the umbrella header.
awk '/^## Use it from your code/{f=1} f&&/^```cpp/{p=1;next} p&&/^```/{exit} p' "$src/README.md" > "$work/readme_example.cpp"
grep -q 'int main' "$work/readme_example.cpp" || fail "no C++ example found under '## Use it from your code' in README.md"
"$cxx" -std=c++20 -fsyntax-only -I "$src/include" -I "$eigen_inc" "$work/readme_example.cpp" ||
  fail "the README's example does not compile"
echo "eigen_only: the README's example compiles"

# Exit code 2 and the message must name what is missing.
expect_refusal() {  # expect_refusal PATTERN COMMAND...
  local pattern=$1; shift
  set +e
  "$@" > "$work/out.txt" 2>&1
  local rc=$?
  set -e
  [[ $rc -eq 2 ]] || { cat "$work/out.txt"; fail "'$*' exited $rc, expected 2"; }
  grep -Eiq "$pattern" "$work/out.txt" || { cat "$work/out.txt"; fail "'$*' does not say '$pattern'"; }
}
expect_refusal 'backend.*dnnl.*(not|without)' "$bin/sdv_train" --backend dnnl --out "$work/r_dnnl"
expect_refusal 'hopper.*mujoco|mujoco.*hopper' "$bin/sdv_train" --env hopper --out "$work/r_hopper"
expect_refusal 'hdf5' "$bin/sdv_train" --dataset "$work/none.hdf5" --out "$work/r_hdf5"

# The Python module without HDF5: the readers and the writer are there and say what is missing.
if [[ $python_module == 1 ]]; then
  PYTHONPATH=$work/build/python /usr/bin/python3 - <<'PY' || fail "the Python module of the Eigen-only build"
import sdv
assert sdv.has_hdf5 is False, sdv.has_hdf5
for call in (lambda: sdv.load_d4rl("x.hdf5"), lambda: sdv.load_minari("x"), lambda: sdv.load_dataset("x"),
             lambda: sdv.make_dataset("pendulum", "random", seed=0, n_steps=200).save_d4rl("y.hdf5")):
    try:
        call()
        raise SystemExit("no error without HDF5")
    except sdv.InvalidArgument as e:
        assert "needs HDF5" in str(e), str(e)
try:
    sdv.make_dataset("hopper", "random", seed=0)
    raise SystemExit("hopper without MuJoCo: no error")
except sdv.InvalidArgument as e:
    assert "needs MuJoCo" in str(e), str(e)
print("eigen_only: the Python module says what a build without HDF5 and MuJoCo lacks")
PY
fi

# The main job, end to end: dataset, SDV and SDV-n, evaluation, normalised scores.
OMP_NUM_THREADS=1 "$bin/sdv_quickstart" --seeds 1 --jobs 1 --model-steps 300 --epochs 1 \
  --out "$work/quickstart" > "$work/quickstart.log" 2>&1 || { tail -30 "$work/quickstart.log"; fail "sdv_quickstart"; }
tail -5 "$work/quickstart.log"
grep -Eq '^sdv-n +[0-9.-]+ ±' "$work/quickstart.log" || fail "the quickstart's report has no sdv-n row"
[[ -s "$work/quickstart/report.json" ]] || fail "the quickstart wrote no report.json"
OMP_NUM_THREADS=1 "$bin/sdv_train" --env toy-continuous --model-steps 200 --epochs 1 --steps-per-epoch 200 --out "$work/train" \
  > "$work/train.log" 2>&1 || { tail -30 "$work/train.log"; fail "sdv_train"; }
[[ -s "$work/train/seed0/report.json" ]] || fail "sdv_train wrote no report.json"
grep -q '"backend": *"eigen"' "$work/train/seed0/config.json" || fail "config.json does not record the eigen backend"
echo "eigen_only: ok"
