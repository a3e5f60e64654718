#!/usr/bin/env bash
# Coverage-guided fuzzing (libFuzzer, through cargo-fuzz, on the stable
# toolchain: no sanitizer, so `-s none`) of every decoder of outside bytes,
# from seeds that tests/it/fuzz.rs writes out of real samples (the fixture bag's
# messages, the shipped policies, the configs, a saved state, service
# requests). Prints one line per target; a crash fails the run and leaves its
# input under fuzz/artifacts/<target>/.
#   fuzz/run.sh [--dev] [SECONDS_PER_TARGET] [TARGET...]   (default 30 s, every target)
# --dev: an unoptimised instrumented build (3 min cold on 2 cores, against
# 13.5 for the optimised one) that runs fewer inputs a second, from the seeds
# alone in a fresh corpus (fuzz/corpus/, grown by longer runs, would take
# minutes to replay unoptimised): CI's short form.
# Needs: cargo install cargo-fuzz --version 0.13.2 --locked.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
profile=()
if [ "${1:-}" = --dev ]; then
  profile=(--dev)
  shift
fi
secs=${1:-30}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(cdr_inputs cdr_requests mcap onnx state_file config_yaml ros_args)
corpus="$root/fuzz/corpus"
if [ ${#profile[@]} -gt 0 ]; then
  corpus=$(mktemp -d)
  trap 'rm -rf "$corpus"' EXIT
fi
MINI_DECISION_FUZZ_CORPUS="$corpus" cargo test --release --quiet --test it --manifest-path "$root/Cargo.toml" -- fuzz:: >/dev/null
cd "$root/fuzz"
start=$(date +%s)
log=$(mktemp)
cargo fuzz build "${profile[@]}" -s none --fuzz-dir . >"$log" 2>&1 || { cat "$log"; exit 1; }
rm -f "$log"
echo "fuzz targets built${profile:+ (${profile[*]})} in $(( $(date +%s) - start )) s"
for t in "${targets[@]}"; do
  log=$(mktemp)
  set +e
  cargo fuzz run "${profile[@]}" -s none --fuzz-dir . "$t" "$corpus/$t" -- \
    -max_total_time="$secs" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 >"$log" 2>&1
  rc=$?
  set -e
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  corp=$(grep -o 'corp: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  printf '%-13s %4s s  %10s runs  cov %6s  corpus %5s  %s\n' "$t" "$secs" "${runs:-?}" \
    "${cov:-?}" "${corp:-?}" "$([ $rc -eq 0 ] && echo ok || echo CRASH)"
  if [ $rc -ne 0 ]; then
    tail -40 "$log"; rm -f "$log"; exit 1
  fi
  rm -f "$log"
done
