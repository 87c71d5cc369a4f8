#!/usr/bin/env bash
# The paper's scripts (clients/experiments/) at their hidden smoke scale (tiny episodes, 2 runs, 1-2
# generations) against a live daemon: each must end with 0 and write its report, with one row per arm
# in the statistics tables (held-out test fitness first, training vs test, then training fitness), one
# comparison per pair of arms with its Holm-adjusted p, the machine and commit, and every PNG plot the
# report shows. Then the dt study (dt_study.py) and the sensitivity study (sensitivity.py), which have
# tables of their own.
source "$(dirname "$0")/common.sh" "$@"
REPO=$(cd "$(dirname "$0")/../.." && pwd)

# The python with matplotlib (Debian's python3-matplotlib, .ci/install-deps): /usr/bin/python3 first,
# since another python3 may come first on the PATH.
PYTHON=""
for candidate in /usr/bin/python3 python3; do
  if "$candidate" -c 'import matplotlib' 2>/dev/null; then PYTHON=$candidate; break; fi
done
[[ -n "$PYTHON" ]] || fail "no python3 with matplotlib (apt-get install python3-matplotlib)"

export PYTHONDONTWRITEBYTECODE=1  # no __pycache__ in the source tree
start_daemon

# run_script NAME OUT [ARGS...]: clients/experiments/NAME.py at smoke scale against the daemon, writing
# into OUT; its log is $WORK/NAME.log, whose tail is shown when it fails.
run_script() {
  local script=$1 out=$2
  shift 2
  if ! "$PYTHON" "$REPO/clients/experiments/$script.py" --url "$URL" --scale smoke --out "$out" --timeout 120 \
      "$@" >"$WORK/$script.log" 2>&1; then
    tail -n 40 "$WORK/$script.log" >&2
    fail "$script.py failed"
  fi
}

# script -> its arms
declare -A ARMS=([fig3_methods]=7 [fig4_fitness]=3 [fig5_samples]=4 [fig7_noise]=2 [fig8_conditions]=3
                 [robust_jitter]=2)
for script in fig3_methods fig4_fitness fig5_samples fig7_noise fig8_conditions robust_jitter; do
  out="$WORK/results/$script"
  start=$SECONDS
  run_script "$script" "$out"
  report="$out/report.md"
  [[ -s "$report" ]] || fail "$script: no report.md"
  want=${ARMS[$script]}
  # A table's rows: those after the first header matching $1 and its separator, up to the first line not a row.
  table_rows() { header="$1" awk '$0 ~ ENVIRON["header"] { on = 1; getline; next } on && /^\|/ { n++; next } on { exit } END { print n + 0 }' "$report"; }
  for header in '^\| arm \| tested \|' '^\| arm \| tested runs \| training mean' '^\| arm \| runs \|'; do
    rows=$(table_rows "$header")
    [[ "$rows" == "$want" ]] || fail "$script: $rows rows in the table '$header', expected $want: $(cat "$report")"
  done
  # The test comparisons come first: one per pair, with the Holm-adjusted p.
  pairs=$(table_rows '^\| a vs b \|')
  [[ "$pairs" == "$((want * (want - 1) / 2))" ]] || fail "$script: $pairs comparisons for $want arms"
  grep -q '^## .*: test fitness$' "$report" || fail "$script: no test-fitness section"
  grep -q '| p Holm (Welch) |' "$report" || fail "$script: no Holm-adjusted p"
  [[ "$(grep -n -m1 '^## .*: test fitness$' "$report" | cut -d: -f1)" -lt \
     "$(grep -n -m1 '^## .*: training fitness$' "$report" | cut -d: -f1)" ]] || fail "$script: training before test"
  # Every arm completed and tested both runs (2/2), and has a mean: once in the test table, once in the training one.
  [[ "$(grep -c '^| [^|]* | 2/2 | [0-9-]' "$report")" == "$((2 * want))" ]] || fail "$script: an arm without 2/2 runs: $(cat "$report")"
  grep -q '^- commit: `[0-9a-f]\{40\}' "$report" || fail "$script: the report does not name the commit"
  grep -q '^- machine: `Linux' "$report" || fail "$script: the report does not name the machine"
  grep -q '"runs": 2' "$report" || fail "$script: the report does not show the spec"
  grep -q '^| best of |' "$report" || fail "$script: the report does not describe how the bests move"
  grep -Eq '\| (rolling|hopping) \|' "$report" || fail "$script: no gait in the movement table"
  grep -q '^| best of | policy | training fitness (m) | distance at jitter 0.05 m |' "$report" \
    || fail "$script: the movement table is not at the test's jitter"
  # "Kept" is relative to the level at zero added perturbation (under the test's jitter), which keeps
  # 100 % in every series: Figure 7's noise 0, the 0.05 m level of the jitter sweep, Figure 8's nominal.
  case $script in
    fig7_noise) reference='^\| 0(\.0)? \|' series=2 ;;
    robust_jitter) reference='^\| 0.05 \|' series=2 ;;
    fig8_conditions) reference='^\| nominal \| [-0-9.]+ ± ' series=1 ;;
    *) reference='' ;;
  esac
  if [[ -n "$reference" ]]; then
    line=$(grep -E -m1 "$reference" "$report" || true)
    # Every other level is tested against the reference: p raw and Holm-adjusted, in the table's header.
    grep -Eq '^\| (noise|start jitter \(m\)|condition) \|.*p (\(paired t\)|vs nominal \(paired t\)) \| p Holm \|' "$report" \
      || fail "$script: the sweep table has no paired test against the reference"
    [[ "$(grep -o '| 100 % |' <<<"$line" | wc -l)" == "$series" ]] \
      || fail "$script: kept is not relative to the reference level: $line"
  fi
  plots=$(grep -o '](\([a-z0-9_]*\.png\))' "$report" | sed 's/^](//; s/)$//')
  [[ -n "$plots" ]] || fail "$script: the report shows no plot"
  for png in $plots; do
    [[ "$(head -c 4 "$out/$png" | od -An -c | tr -d ' ')" == "211PNG" ]] || fail "$script: $png is not a PNG"
  done
  csvs=("$out"/*_runs.csv)
  [[ -s "${csvs[0]}" ]] || fail "$script: no runs CSV"
  for csv in "${csvs[@]}"; do [[ -s "$csv" ]] || fail "$script: $csv is empty"; done
  echo "ok $script ($((SECONDS - start)) s, $want arms, plots: $(echo $plots))"
done
# The scripts beyond the paper (issue 22): terrain (open loop vs feedback, the experiment's statistics and
# the movement table), slopes (the uphill table per slope, Holm-adjusted) and steering (the displacement
# along the goal per heading for the specialists and the generalist, and its share).
for script in beyond_terrain beyond_slopes beyond_steering; do
  out="$WORK/results/$script"
  run_script "$script" "$out"
  report="$out/report.md"
  [[ -s "$report" ]] || fail "$script: no report.md"
  grep -q '^## .*: test fitness$' "$report" || fail "$script: no test-fitness section"
  grep -q '^- commit: `[0-9a-f]\{40\}' "$report" || fail "$script: the report does not name the commit"
  case $script in
    beyond_terrain)
      grep -q '^| open loop | 2/2 |' "$report" && grep -q '^| feedback | 2/2 |' "$report" ||
        fail "$script: both arms, 2 tested runs each: $(cat "$report")"
      grep -q '^| best of |' "$report" || fail "$script: no movement table" ;;
    beyond_slopes)
      for slope in 0 5 10 15; do
        grep -Eq "^\| $slope \| [-0-9.e+]+ ± [-0-9.e+]+ \(n=2\) \| [-0-9.e+]+ ± [-0-9.e+]+ \(n=2\) \|" "$report" ||
          fail "$script: no row for slope $slope: $(cat "$report")"
      done
      grep -q '| p (Welch) | p Holm |' "$report" || fail "$script: no Holm-adjusted p" ;;
    beyond_steering)
      for heading in 0 45 90 135 180 225 270 315; do
        grep -Eq "^\| $heading \| [-0-9.e+]+ \| ±[-0-9.e+]+ \| 16 \| [-0-9.e+]+ \| ±[-0-9.e+]+ \| 16 \|" "$report" ||
          fail "$script: no row for heading $heading (2 runs x 8 faces a side): $(cat "$report")"
      done
      grep -q "of the specialists' mean (target: at least 0.5)" "$report" || fail "$script: no share line" ;;
  esac
  echo "$script: report with its tables"
done
# The steering policy under sensor noise (beyond_sensor_noise.py): the smoke steering experiment's feedback
# arm, 2 runs x 4 headings a level, at the four noise levels.
out="$WORK/results/beyond_sensor_noise"
run_script beyond_sensor_noise "$out"
for level in 0 1 2 4; do
  grep -Eq "^\| ${level}x \| [0-9.]+ \| [0-9.]+ \| [0-9.]+ % \| [-0-9.e+]+ \| ±[-0-9.e+]+ \| 8 \|" "$out/report.md" ||
    fail "beyond_sensor_noise: no row for noise ${level}x (2 runs x 4 headings): $(cat "$out/report.md")"
done
echo "beyond_sensor_noise: report with its table"
# The dt study (dt_study.py): its own report, no experiment. With no policies in --out it trains both gaits
# (at smoke scale), evaluates the three gaits at the four dt and times `tensegrity eval`.
out="$WORK/results/dt_study"
start=$SECONDS
run_script dt_study "$out" --cli "$TENSEGRITY"
report="$out/report.md"
[[ -s "$report" ]] || fail "dt_study: no report.md"
grep -q '^- commit: `[0-9a-f]\{40\}' "$report" || fail "dt_study: the report does not name the commit"
for file in grid_best_policy.json ccea_best_policy.json training.json dt_study.png; do
  [[ -s "$out/$file" ]] || fail "dt_study: no $file"
done
[[ "$(head -c 4 "$out/dt_study.png" | od -An -c | tr -d ' ')" == "211PNG" ]] || fail "dt_study: dt_study.png is not a PNG"
# One row per gait and dt in the results table (3 x 4), 3 of them the 0.25 ms reference; one per gait, dt
# and set (test, nominal) in the movement table; one per dt in the time table.
rows=$(grep -c '^| \(grid\|ccea\|fixture\) | [0-9.]* | 2 | [0-9]' "$report")
[[ "$rows" == 12 ]] || fail "dt_study: $rows rows of test fitness, expected 12: $(cat "$report")"
[[ "$(grep -c '| (reference) |' "$report")" == 3 ]] || fail "dt_study: not 3 reference rows"
[[ "$(grep -c '^| \(grid\|ccea\|fixture\) | [0-9.]* | \(test\|nominal\) |' "$report")" == 24 ]] \
  || fail "dt_study: the movement table has not 24 rows"
[[ "$(grep -c '^| \(2\|1\|0.5\|0.25\) | [0-9]* | [0-9.]* |' "$report")" == 4 ]] || fail "dt_study: no time per dt"
# Every episode in the CSV: per gait and dt 2 test seeds and 1 nominal, and the 6 seeds of the issue.
[[ "$(($(wc -l <"$out/dt_study_episodes.csv") - 1))" == "$((3 * 4 * 3 + 6))" ]] || fail "dt_study: episodes missing from the CSV"
# Run again: it reads the trained policies back instead of training (the committed study re-runs so).
"$PYTHON" "$REPO/clients/experiments/dt_study.py" --url "$URL" --scale smoke --out "$out" --timeout 120 \
  --cli "$TENSEGRITY" >"$WORK/dt_study2.log" 2>&1 || fail "dt_study.py (second run) failed: $(tail "$WORK/dt_study2.log")"
if grep -q 'training' "$WORK/dt_study2.log"; then fail "dt_study: the second run trained again: $(cat "$WORK/dt_study2.log")"; fi
grep -q 'trained by job' "$report" || fail "dt_study: the second report does not say how the gaits were trained"
echo "ok dt_study ($((SECONDS - start)) s)"

# The sensitivity study (sensitivity.py): the defaults, the 3 undone model changes and 10 constants at 2
# levels, each measured three ways, with the ranking of the constants and of the methods.
out="$WORK/results/sensitivity"
start=$SECONDS
run_script sensitivity "$out"
report="$out/report.md"
[[ -s "$report" && -s "$out/results.json" ]] || fail "sensitivity: no report.md or results.json"
grep -q '^- commit: `[0-9a-f]\{40\}' "$report" || fail "sensitivity: the report does not name the commit"
rows=$(grep -c '^| [^|]* | [^|]* | [0-9.-]* \[[^]]*\] | [0-9]* % |' "$report")
[[ "$rows" == 24 ]] || fail "sensitivity: $rows rows in the main table, expected 24: $(cat "$report")"
[[ "$(grep -c '^| [0-9]* | [^|]* | [0-9.]*x |' "$report")" == 10 ]] || fail "sensitivity: the ranking has not 10 constants"
[[ "$(grep -c 'wave-grid best | [0-9.e-]* | [0-9.e-]* |' "$report")" == 24 ]] || fail "sensitivity: the movement table misses rows"
echo "ok sensitivity ($((SECONDS - start)) s)"
echo "PASS paper_scripts"
