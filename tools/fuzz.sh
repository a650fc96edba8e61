#!/usr/bin/env bash
# Run the property-based tests with many random hypothesis seeds (CI runs them
# derandomized, so it never flakes). Usage: tools/fuzz.sh [SEEDS] [EXAMPLES_FACTOR]
#   tools/fuzz.sh 50        # seeds 1..50
# Prints one line per seed and a summary; exits 1 if any seed failed.
set -uo pipefail
cd "$(dirname "$0")/.."
seeds="${1:-20}"
tests=(tests/test_cdp.py tests/test_belief.py tests/test_policies.py)
[ -f tests/test_diagnose.py ] && tests+=(tests/test_diagnose.py)
[ -f tests/test_htn_loader.py ] && tests+=(tests/test_htn_loader.py)
[ -f tests/test_lifted.py ] && tests+=(tests/test_lifted.py)
[ -f tests/test_fast_checks.py ] && tests+=(tests/test_fast_checks.py)
export CDP_HYPOTHESIS_PROFILE=fuzz
failed=()
for s in $(seq 1 "$seeds"); do
  if python -m pytest -q -p no:cacheprovider -x "${tests[@]}" --hypothesis-seed="$s" \
      > "/tmp/cdp-fuzz-$s.log" 2>&1; then
    echo "seed $s: ok"
    rm -f "/tmp/cdp-fuzz-$s.log"
  else
    echo "seed $s: FAILED (log: /tmp/cdp-fuzz-$s.log)"
    failed+=("$s")
  fi
done
echo "{\"seeds\": $seeds, \"failed\": [$(IFS=,; echo "${failed[*]}")]}"
[ ${#failed[@]} -eq 0 ]
