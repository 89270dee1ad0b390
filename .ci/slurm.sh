#!/usr/bin/env bash
# Slurm CI: a real single-node Slurm (Debian's slurm-wlm and munge) on localhost runs the
# script `trmeta slurm` writes for Minigolf's `ci` profile, in 2 shards per stage.
#   1. Its tables are byte-identical to a plain `trmeta run` (manifest.json aside: it records
#      the command line and threads).
#   2. A forced failure of one train shard is reported by the script's check job (non-zero
#      exit, the failed task named), the report job never runs, and a resubmission of the same
#      script resumes: the collect shards and the surviving train shard compute nothing, and
#      the tables again equal the plain run's.
# Installs slurm-wlm and munge when missing (apt-get, as root or with sudo); starts munged (if
# none runs), slurmctld and slurmd with a configuration in a temporary directory, and stops
# what it started at the end, also on failure.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
spec=minigolf
profile=ci

sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo=sudo; fi
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  echo "-- installing slurm-wlm and munge"
  $sudo apt-get update -q >/dev/null
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q slurm-wlm munge >/dev/null
fi

cargo build --release --locked -q
bin="$root/target/release/trmeta"

work=$(mktemp -d /tmp/trmeta-slurm.XXXXXX)
chmod 755 "$work"
started_munge=""
cleanup() {
  set +e
  if [ -n "${SLURM_CONF:-}" ] && [ -f "$SLURM_CONF" ]; then
    scancel --user="$(id -un)" >/dev/null 2>&1
    for pid in "$work/slurmd.pid" "$work/slurmctld.pid"; do
      [ -f "$pid" ] && $sudo kill "$(cat "$pid")" 2>/dev/null
    done
  fi
  if [ -n "$started_munge" ]; then $sudo pkill -x munged; fi
  sleep 1
  rm -rf "$work"
}
trap cleanup EXIT

# munge: the key Debian's package made; the daemon unless one runs already.
if ! pgrep -x munged >/dev/null; then
  if [ ! -s /etc/munge/munge.key ]; then $sudo mungekey --create >/dev/null 2>&1 || true; fi
  $sudo mkdir -p /run/munge
  $sudo chown munge:munge /run/munge 2>/dev/null || true
  if [ "$(id -u)" -eq 0 ]; then munged --force 2>/dev/null; else $sudo -u munge munged 2>/dev/null; fi
  started_munge=yes
fi
munge -n | unmunge >/dev/null

# slurm: one node (this machine, as `localhost`), one partition, no accounting database (the
# check job then reads states from scontrol; MinJobAge keeps them for the whole test).
cpus=$(nproc)
export SLURM_CONF="$work/slurm.conf"
mkdir -p "$work/state" "$work/spool"
cat >"$SLURM_CONF" <<EOF
ClusterName=trmeta-ci
SlurmctldHost=localhost
SlurmUser=$(id -un)
AuthType=auth/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MinJobAge=3600
NodeName=localhost CPUs=$cpus RealMemory=1000 State=UNKNOWN
PartitionName=ci Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
$sudo slurmctld -f "$SLURM_CONF"
$sudo slurmd -f "$SLURM_CONF" -N localhost
for _ in $(seq 60); do
  if sinfo -h -o %T 2>/dev/null | grep -qx idle; then break; fi
  sleep 1
done
sinfo -h -o "%P %T %c" | grep -q idle || { echo "slurm did not come up"; cat "$work"/*.log; exit 1; }
echo "-- slurm up: $(sinfo -h -o '%P %T %c CPUs')"

# The field of a job's (or array task's) scontrol record.
field() { scontrol -o show job "$1" | grep -o "$2=[^ ]*" | cut -d= -f2 | sort -u | paste -sd,; }

# Waits until no job of ours is queued or running (at most 10 minutes).
wait_idle() {
  for _ in $(seq 600); do
    if [ -z "$(squeue -h -u "$(id -un)" 2>/dev/null)" ]; then return 0; fi
    sleep 1
  done
  echo "jobs still queued after 10 minutes:"; squeue; exit 1
}

# Submits the script in directory $1, prints its "submitted" line into $1/submitted.
submit() {
  (cd "$1" && bash submit.sh | tee -a submitted | grep '^submitted')
}
id_of() { grep '^submitted' "$1/submitted" | tail -1 | grep -o " $2=[0-9]*" | cut -d= -f2; }

tables_equal() {
  diff -r -x manifest.json "$work/plain/results/$spec/$profile" "$1/results/$spec/$profile"
}

echo "-- the plain run"
mkdir -p "$work/plain"
cp -r specs "$work/plain/"
(cd "$work/plain" && "$bin" run "specs/$spec.toml" --profile $profile --quiet >/dev/null)

echo "-- 1. the generated script on the cluster"
mkdir -p "$work/ok"
cp -r specs "$work/ok/"
(cd "$work/ok" && "$bin" slurm "specs/$spec.toml" --profile $profile --shards 2 --out submit.sh)
submit "$work/ok"
wait_idle
report=$(id_of "$work/ok" report)
check=$(id_of "$work/ok" check)
[ "$(field "$report" JobState)" = COMPLETED ] || { echo "report job: $(field "$report" JobState)"; cat "$work"/ok/slurm-logs/*/*; exit 1; }
[ "$(field "$check" JobState)" = CANCELLED ] || { echo "check job should be cancelled, is $(field "$check" JobState)"; exit 1; }
tables_equal "$work/ok"
echo "   every table equals the plain run's; the check job was cancelled (nothing failed)"

echo "-- 2. one train shard forced to fail, then the script resubmitted"
mkdir -p "$work/fail"
cp -r specs "$work/fail/"
cat >"$work/fail/trmeta-or-fail" <<EOF
#!/usr/bin/env bash
# trmeta, except that train shard 1/2 fails while the file FAIL exists.
if [ -e "$work/fail/FAIL" ] && [[ " \$* " == *" --shard 1/2 --stage train "* ]]; then
  echo "forced failure of train shard 1/2" >&2
  exit 3
fi
exec "$bin" "\$@"
EOF
chmod +x "$work/fail/trmeta-or-fail"
touch "$work/fail/FAIL"
(cd "$work/fail" && "$bin" slurm "specs/$spec.toml" --profile $profile --shards 2 \
  --binary "$work/fail/trmeta-or-fail" --out submit.sh)
submit "$work/fail"
wait_idle
train=$(id_of "$work/fail" train)
report=$(id_of "$work/fail" report)
check=$(id_of "$work/fail" check)
[ "$(field "${train}_1" JobState)" = FAILED ] || { echo "train task 1: $(field "${train}_1" JobState)"; exit 1; }
[ "$(field "$check" JobState)" = FAILED ] || { echo "check job: $(field "$check" JobState)"; exit 1; }
[ "$(field "$report" JobState)" != COMPLETED ] || { echo "the report ran after a failure"; exit 1; }
[ ! -e "$work/fail/results" ] || { echo "tables written after a failure"; exit 1; }
checklog=$(ls "$work"/fail/slurm-logs/*/trmeta-$spec-check-*.out)
grep -q "a job failed" "$checklog"
grep -q "^${train}_1 trmeta-$spec-train FAILED exit=3:0" "$checklog" || { echo "check log:"; cat "$checklog"; exit 1; }
echo "   the check job failed and named the task:"
sed 's/^/     /' "$checklog"
rm "$work/fail/FAIL"
mkdir -p "$work/fail/first-logs"
mv "$work"/fail/slurm-logs/*/* "$work/fail/first-logs/"
submit "$work/fail"
wait_idle
report=$(id_of "$work/fail" report)
[ "$(field "$report" JobState)" = COMPLETED ] || { echo "resubmitted report job: $(field "$report" JobState)"; exit 1; }
logs=$(dirname "$checklog")
for t in 0 1; do
  grep -q "^shard $t/2: computed 0 jobs" "$logs"/trmeta-$spec-collect-*_$t.out \
    || { echo "collect shard $t recomputed:"; cat "$logs"/trmeta-$spec-collect-*_$t.out; exit 1; }
done
grep -q "^shard 0/2: computed 0 jobs" "$logs"/trmeta-$spec-train-*_0.out \
  || { echo "train shard 0 recomputed"; cat "$logs"/trmeta-$spec-train-*_0.out; exit 1; }
grep -q "^shard 1/2: computed [1-9]" "$logs"/trmeta-$spec-train-*_1.out \
  || { echo "train shard 1 computed nothing"; cat "$logs"/trmeta-$spec-train-*_1.out; exit 1; }
tables_equal "$work/fail"
echo "   the resubmission resumed (collect and train shard 0 all cached, train shard 1 computed) and its tables equal the plain run's"
echo "-- slurm: ok"
