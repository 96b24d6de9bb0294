#!/usr/bin/env bash
# Fuzzing (Reliability, item 4): builds sdv's libFuzzer targets with clang 14
# (-fsanitize=fuzzer,address,undefined, UBSan aborting on the first error) and runs each for a
# bounded time from its committed seed corpus (tests/fuzz/corpus/<target>/):
#   param_file  nn::load_parameters (Mlp, GaussianMlp, actor), checkpoints, BinaryReader
#   d4rl_hdf5   data::load_d4rl_hdf5 (needs libhdf5-dev)
# A crash, a sanitizer report, an exception other than sdv::Error, a hang (-timeout) or an
# allocation over the limits fails the script; the input that did it is kept under
# $FUZZ_DIR/artifacts/<target>/ and the command to reproduce it is printed.
#
#   bash scripts/fuzz.sh                  # both targets, FUZZ_SECONDS (60) each
#   FUZZ_SECONDS=600 bash scripts/fuzz.sh d4rl_hdf5
#   bash scripts/fuzz.sh --make-corpus    # rewrite the seed corpus (after a format change)
#
# Installs what it needs (clang-14, libclang-rt-14-dev for libFuzzer; Eigen and HDF5 come from
# scripts/install_deps.sh) with apt-get, through sudo when not root.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
out=${FUZZ_DIR:-$root/build-fuzz}
seconds=${FUZZ_SECONDS:-60}
make_corpus=0
targets=()
for a in "$@"; do
  case $a in
    --make-corpus) make_corpus=1 ;;
    param_file|d4rl_hdf5) targets+=("$a") ;;
    *) echo "usage: $0 [--make-corpus] [param_file] [d4rl_hdf5]" >&2; exit 2 ;;
  esac
done

# --- toolchain -------------------------------------------------------------------------------
CXX_FUZZ=${CXX_FUZZ:-clang++-14}
fuzzer_rt() { ls /usr/lib/llvm-14/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a >/dev/null 2>&1; }
if ! command -v "$CXX_FUZZ" >/dev/null || ! fuzzer_rt || ! [[ -d /usr/include/eigen3 ]]; then
  SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO="sudo"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends \
    clang-14 libclang-rt-14-dev libeigen3-dev libhdf5-dev
fi
hdf5_flags=()
if pkg-config --exists hdf5 2>/dev/null; then
  read -r -a hdf5_flags <<<"-DSDV_WITH_HDF5=1 $(pkg-config --cflags --libs hdf5)"
elif [[ -f /usr/include/hdf5/serial/hdf5.h ]]; then
  hdf5_flags=(-DSDV_WITH_HDF5=1 -I/usr/include/hdf5/serial -L/usr/lib/x86_64-linux-gnu/hdf5/serial -lhdf5)
fi
[[ ${#targets[@]} -gt 0 ]] || targets=(param_file d4rl_hdf5)
if [[ ${#hdf5_flags[@]} -eq 0 ]]; then
  echo "fuzz.sh: no HDF5 found: skipping the d4rl_hdf5 target" >&2
  targets=("${targets[@]/d4rl_hdf5/}")
fi

# -O1 -g as libFuzzer recommends; the targets include sdv's headers only (no OpenMP).
common=(-std=c++20 -O1 -g -fno-omit-frame-pointer -fsanitize=fuzzer,address,undefined
        -fno-sanitize-recover=undefined -I"$root/include" -I/usr/include/eigen3)
mkdir -p "$out"
build() {  # build NAME SOURCE: builds $out/NAME unless it is newer than the sources
  local name=$1 src=$2 exe="$out/$1"
  if [[ -x $exe && -z $(find "$root/include" "$root/tests/fuzz" "$root/tests/bad_input" -newer "$exe" -name '*.[hc]pp' | head -1) ]]; then
    return
  fi
  echo "fuzz.sh: building $name"
  local t0=$SECONDS
  "$CXX_FUZZ" "${common[@]}" "$src" -o "$exe" "${hdf5_flags[@]}"
  echo "fuzz.sh: built $name in $((SECONDS - t0))s"
}

if [[ $make_corpus -eq 1 ]]; then
  # An ordinary (not fuzzing) build of the generator.
  "$CXX_FUZZ" -std=c++20 -O1 -I"$root/include" -I/usr/include/eigen3 \
    tests/fuzz/make_seed_corpus.cpp -o "$out/make_seed_corpus" "${hdf5_flags[@]}"
  rm -rf tests/fuzz/corpus/param_file tests/fuzz/corpus/d4rl_hdf5
  "$out/make_seed_corpus" tests/fuzz/corpus
  exit 0
fi

export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
# Reports need source lines to be attributed (classify_report): clang-14's own symbolizer, which
# the llvm-14 package brings even where no unversioned llvm-symbolizer is on the PATH.
if [[ -z ${ASAN_SYMBOLIZER_PATH:-} && -x /usr/lib/llvm-14/bin/llvm-symbolizer ]]; then
  export ASAN_SYMBOLIZER_PATH=/usr/lib/llvm-14/bin/llvm-symbolizer
fi
# Leaks inside libhdf5 on corrupt files are HDF5's (tests/fuzz/README.md); sdv's are findings.
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$root/tests/fuzz/lsan.supp:print_suppressions=0}
# Per target: sdv's own readers must never ask for more memory than the file justifies, so a
# malloc over 1 GB is a finding. libhdf5 (not sdv) mallocs sizes read from corrupt headers and
# handles NULL itself: there an impossible malloc returns NULL (allocator_may_return_null=1), as
# glibc's would, and only allocations over 2 GB that succeed count.
asan_options() {
  case $1 in
    d4rl_hdf5) echo "abort_on_error=1:detect_leaks=1:allocator_may_return_null=1" ;;
    *) echo "abort_on_error=1:detect_leaks=1:allocator_may_return_null=0" ;;
  esac
}
malloc_limit() { case $1 in d4rl_hdf5) echo 2048 ;; *) echo 1024 ;; esac; }
# Which code a crash report points at: the first stack frame that is not the sanitizers',
# libFuzzer's, libc's or the C/C++ runtime's, nor in HDF5's filter libraries (zlib, szip/libaec,
# which only libhdf5 calls), so that their caller decides. A frame of the fuzz binary itself,
# "(/path/fuzz_<target>+0x...)", has no source line: it is the sanitizer runtime's (its
# interceptors, whatever their name: __interceptor_memcpy, strdup, MemcmpInterceptorCommon, ...) or
# libFuzzer's, and is skipped; sdv's and the target's own code is built with -g and has one, and a
# report where it has none was not symbolized. Prints "hdf5 <function> (<error>)" (inside libhdf5:
# HDF5 1.10 parsing a corrupt file; tests/fuzz/README.md), "sdv" (a finding), "none" (no stack: no
# crash) or "unknown ..." (a finding).
bin_frame='\(/[^ ]*/fuzz_[a-z0-9_]+\+0x[0-9a-f]+\)'
runtime_frame="^ *#[0-9]+ 0x[0-9a-f]+ .*$bin_frame"
unsymbolized_own_frame="^ *#[0-9]+ 0x[0-9a-f]+ in (sdv::|LLVMFuzzerTestOneInput|Eigen::).*$bin_frame"
nameless_frame="^ *#[0-9]+ 0x[0-9a-f]+ +$bin_frame"
source_line='\.(c|cc|cpp|h|hpp):[0-9]+'
# Not symbolized: one of sdv's (or the target's) frames without a source line, or frames without
# even a name and no source line anywhere in the report.
unsymbolized() {
  grep -qE "$unsymbolized_own_frame" <<<"$1" || { grep -qE "$nameless_frame" <<<"$1" && ! grep -qE "$source_line" <<<"$1"; }
}
classify_report() {
  local report=$1 first
  first=$(grep -E '^ *#[0-9]+ 0x[0-9a-f]+ ' <<<"$report" |
          grep -vE ' in (__sanitizer|__asan|__interceptor|__ubsan|__lsan|fuzzer::|__libc|__GI_|__pthread|pthread_kill|raise|abort|__assert|__memcpy|__memmove|__memset|memcpy|memmove|memset|malloc|calloc|realloc|free|operator new|operator delete|_start)|/libc\.so|/libm\.so|/libz\.so|/libsz\.so|/libaec\.so|libstdc\+\+|ld-linux|libgcc_s|sanitizer_common|compiler-rt' |
          grep -vE "$runtime_frame" |
          head -1)
  if [[ -z $(grep -E '^ *#[0-9]+ 0x[0-9a-f]+ ' <<<"$report") ]]; then echo "none"
  elif unsymbolized "$report"; then
    echo "unknown (a stack without source lines: no symbolizer?)"
  elif [[ -z $first ]]; then echo "unknown"
  elif [[ $first == *libhdf5* ]]; then
    # Name it by the first libhdf5 function with a symbol (its static functions have none).
    local named
    named=$(grep -E '^ *#[0-9]+ 0x[0-9a-f]+ in H5[A-Za-z0-9_]+ .*libhdf5' <<<"$report" | head -1 | sed -E 's/.* in (H5[A-Za-z0-9_]+) .*/\1/')
    echo "hdf5 ${named:-libhdf5} ($(grep -oE 'ERROR: [A-Za-z]+: [A-Za-z-]+' <<<"$report" | head -1 | sed 's/ERROR: //'))"
  elif [[ $first == *include/sdv/* || $first == *tests/fuzz/* || $first == *LLVMFuzzerTestOneInput* ]]; then echo "sdv"
  else echo "unknown"
  fi
}
# classify_report on stacks of the shapes met so far (a wrong attribution either hides a finding
# or fails CI on libhdf5's crash): checked on every run, before fuzzing.
check_classifier() {
  local bin="(/b/build-fuzz/fuzz_d4rl_hdf5+0x93383) (BuildId: de5d)" h5="(/lib/x86_64-linux-gnu/libhdf5_serial.so.103+0x23b4e5) (BuildId: e923)"
  local top="    #9 0x55d1 in LLVMFuzzerTestOneInput /b/tests/fuzz/fuzz_d4rl_hdf5.cpp:40:34"
  local -a cases=(
    "hdf5 H5T_copy (AddressSanitizer: heap-buffer-overflow)|==1==ERROR: AddressSanitizer: heap-buffer-overflow on address 0x6020
    #0 0x55b5 in __interceptor_memcpy $bin
    #1 0x7f6d  $h5
    #2 0x7f6e in H5T_copy $h5
    #3 0x55d0 in sdv::data::load_d4rl_hdf5(std::string const&) /b/include/sdv/data/d4rl_hdf5.hpp:610:7
$top"
    "hdf5 H5O_msg_read_oh (AddressSanitizer: heap-buffer-overflow)|==2==ERROR: AddressSanitizer: heap-buffer-overflow on address 0x6120
    #0 0x5605 in MemcmpInterceptorCommon(void*, int (*)(void const*, void const*, unsigned long), void const*, void const*, unsigned long) $bin
    #1 0x5606 in memcmp $bin
    #2 0x7f32  $h5
    #3 0x7f33 in H5O_msg_read_oh $h5
$top"
    "hdf5 H5MM_xstrdup (AddressSanitizer: heap-buffer-overflow)|==9==ERROR: AddressSanitizer: heap-buffer-overflow on address 0x6120
    #0 0x5605 in strdup $bin
    #1 0x7f94 in H5MM_xstrdup $h5
    #2 0x7f95  $h5
    #3 0x7f96 in H5O_msg_read_oh $h5
$top"
    "hdf5 H5Z_pipeline (AddressSanitizer: heap-buffer-overflow)|==3==ERROR: AddressSanitizer: heap-buffer-overflow on address 0x6120
    #0 0x5605 in __interceptor_memcpy $bin
    #1 0x7f10 in inflate (/lib/x86_64-linux-gnu/libz.so.1+0xa1b2) (BuildId: 11)
    #2 0x7f32 in H5Z_pipeline $h5
$top"
    "sdv|==4==ERROR: AddressSanitizer: heap-buffer-overflow on address 0x6020
    #0 0x5605 in MemcmpInterceptorCommon(void*, int (*)(void const*, void const*, unsigned long), void const*, void const*, unsigned long) $bin
    #1 0x5606 in memcmp $bin
    #2 0x55d0 in sdv::data::h5::read_vlen_string_raw(long) /b/include/sdv/data/d4rl_hdf5.hpp:350:7
$top"
    "hdf5 H5G_traverse (AddressSanitizer: stack-overflow)|==5==ERROR: AddressSanitizer: stack-overflow on address 0x7ffd
    #0 0x7f30  $h5
    #1 0x7f31 in H5G_traverse $h5
    #2 0x7f30  $h5
    #3 0x7f31 in H5G_traverse $h5"
    "unknown (a stack without source lines: no symbolizer?)|==6==ERROR: AddressSanitizer: heap-buffer-overflow on address 0x6020
    #0 0x5605 in __interceptor_memcpy $bin
    #1 0x55d0 in sdv::data::h5::read_numeric(long) $bin
    #2 0x7f32 in H5Dread $h5
$top"
    "none|==7==WARNING: AddressSanitizer failed to allocate 0x20000000000 bytes"
    "unknown (a stack without source lines: no symbolizer?)|==8==ERROR: AddressSanitizer: heap-buffer-overflow on address 0x6020
    #0 0x5605 $bin
    #1 0x5606 $bin
    #2 0x7f32 in H5T_copy $h5")
  local c want got
  for c in "${cases[@]}"; do
    want=${c%%|*}
    got=$(classify_report "${c#*|}")
    if [[ $got != "$want" ]]; then
      echo "fuzz.sh: classify_report: '$got' for a stack that is '$want':" >&2
      echo "${c#*|}" >&2
      exit 1
    fi
  done
}
check_classifier

# Reruns a kept input alone in a fresh process and classifies what it prints.
replay() {
  local t=$1 f=$2
  ASAN_OPTIONS=${ASAN_OPTIONS:-$(asan_options "$t")} timeout 120 "$out/fuzz_$t" -timeout=10 \
    -rss_limit_mb=2048 -malloc_limit_mb="$(malloc_limit "$t")" "$f" 2>&1 || true
}

# A target's temporary input file (/dev/shm or /tmp, named by its process id: tests/fuzz/) is
# removed when the process exits normally; fork mode's children that crash or are stopped leave
# theirs. Removes those whose process is gone.
remove_orphan_inputs() {
  local f pid
  for f in /dev/shm/sdv_fuzz_*_*.* /tmp/sdv_fuzz_*_*.*; do
    [[ -f $f ]] || continue
    pid=${f##*_}
    pid=${pid%%.*}
    [[ $pid =~ ^[0-9]+$ ]] || continue
    kill -0 "$pid" 2>/dev/null || rm -f "$f"
  done
}

status=0
for t in "${targets[@]}"; do
  [[ -n $t ]] || continue
  build "fuzz_$t" "tests/fuzz/fuzz_$t.cpp"
  # New inputs go to a working corpus under $out; the committed seeds stay as they are.
  work="$out/corpus/$t" art="$out/artifacts/$t/"
  rm -rf "$art"
  mkdir -p "$work" "$art"
  # libhdf5 1.10 crashes inside its own parser on some corrupt files, which sdv cannot prevent
  # without parsing HDF5 itself: the HDF5 target runs in fork mode and goes on after a crash.
  # Each crashed child writes its sanitizer report to $out/reports/<target>/report.<pid>
  # (log_path), and each kept input is rerun alone; both are classified (classify_report above).
  # sdv's own targets stop at the first crash.
  mode=() log_opt=""
  reports="$out/reports/$t"
  rm -rf "$reports"
  if [[ $t == d4rl_hdf5 ]]; then
    mode=(-fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1)
    mkdir -p "$reports"
    log_opt=":log_path=$reports/report"
  fi
  echo "fuzz.sh: fuzzing $t for ${seconds}s (seeds: tests/fuzz/corpus/$t)"
  set +e
  ASAN_OPTIONS="${ASAN_OPTIONS:-$(asan_options "$t")}$log_opt" UBSAN_OPTIONS="$UBSAN_OPTIONS$log_opt" \
  "$out/fuzz_$t" "${mode[@]}" -max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb="$(malloc_limit "$t")" \
    -timeout=10 -max_len=65536 -seed="${FUZZ_SEED:-1}" -print_final_stats=1 -artifact_prefix="$art" \
    "$work" "tests/fuzz/corpus/$t" >"$out/fuzz_$t.log" 2>&1
  rc=$?
  set -e
  # Final statistics (fork mode prints its own progress lines instead).
  { grep -E '^(stat::number_of_executed_units|stat::peak_rss_mb)' "$out/fuzz_$t.log" ||
    grep -E '^#[0-9]+: cov: ' "$out/fuzz_$t.log" | tail -1; } | sed "s/^/fuzz.sh: $t: /" || true
  findings=0 known=0 alone=0 inputs=0 reported=0
  declare -A where=()
  # 1. The reports written when the children crashed (fork mode): the stack of the crash itself.
  for r in "$reports"/report.*; do
    [[ -f $r ]] || continue
    c=$(classify_report "$(cat "$r")")
    case $c in
      none) ;;  # warnings only (allocator_may_return_null), no crash
      hdf5*) reported=$((reported + 1)) ;;
      *) findings=$((findings + 1))
         echo "fuzz.sh: FINDING in $t ($c code), the report written when it crashed ($r):" >&2
         head -n 40 "$r" >&2 ;;
    esac
  done
  # 2. Each kept input, rerun alone.
  for f in "$art"*; do
    [[ -f $f ]] || continue
    inputs=$((inputs + 1))
    c=$(classify_report "$(replay "$t" "$f")")
    if [[ $c == hdf5* ]]; then
      known=$((known + 1))
      where[${c#hdf5 }]=$(( ${where[${c#hdf5 }]:-0} + 1 ))
    elif [[ $c == none && ${#mode[@]} -gt 0 ]]; then
      # It crashed only after the inputs the child ran before it: sdv's loader keeps no state
      # between calls, libhdf5 does (its free lists and caches, which ASan does not see into).
      # Such an input is attributed by the report of step 1, below.
      alone=$((alone + 1))
    else
      findings=$((findings + 1))
      echo "fuzz.sh: FINDING in $t ($c code): reproduce with: $out/fuzz_$t $f" >&2
    fi
  done
  if [[ $alone -gt 0 && $reported -lt $inputs ]]; then
    # Fewer libhdf5 reports than kept inputs: a crash that did not recur alone has no report.
    findings=$((findings + 1))
    echo "fuzz.sh: FINDING in $t: $alone input(s) did not crash when rerun alone, and only $reported of $inputs crashes left a report in libhdf5 ($reports)" >&2
  fi
  if [[ $known -gt 0 || $alone -gt 0 ]]; then
    echo "fuzz.sh: $t: $((known + alone)) input(s) crashed inside libhdf5 itself (HDF5 1.10 on corrupt files; see tests/fuzz/README.md), by first HDF5 frame:"
    for w in "${!where[@]}"; do echo "fuzz.sh:   ${where[$w]} x $w"; done
    [[ $alone -gt 0 ]] && echo "fuzz.sh:   $alone x only after earlier inputs in the same process (libhdf5's state; the crash's own report is in libhdf5)"
  fi
  unset where
  if [[ $findings -gt 0 || ( $rc -ne 0 && ${#mode[@]} -eq 0 ) ]]; then
    status=1
    echo "fuzz.sh: FINDING in $t (libFuzzer exit $rc); last lines of $out/fuzz_$t.log:" >&2
    tail -n 40 "$out/fuzz_$t.log" >&2
  else
    echo "fuzz.sh: $t: no findings in sdv's code in ${seconds}s"
  fi
  remove_orphan_inputs
done
exit $status
