#!/bin/busybox sh
# PID 1 of the throwaway tools/vcan guest.  Packed into the initramfs by
# `tools/vcan`; it is not meant to be run on the host.
#
# Protocol with the host (all files live in the job directory JOB, a temp dir
# on the host that the guest sees at the same path through the 9p share):
#   JOB/ifaces   in   one vcan interface name per line
#   JOB/job.sh   in   executable script: sets the caller's env, cd's, execs CMD
#   JOB/booted   out  created as soon as the host filesystem is mounted
#   JOB/stdout   out  CMD's standard output
#   JOB/stderr   out  CMD's standard error (and errors of this init)
#   JOB/rc       out  CMD's exit status, written last (atomically via rename)
# The host's / is exported as mount tag "hostroot", JOB itself as "vcanjob".
# The serial console (kernel messages, this script's log) goes to a file the
# host keeps out of the caller's output.

PATH=/bin
export PATH
/bin/busybox mkdir -p /bin /proc /sys /dev /mnt /tmp
/bin/busybox --install -s /bin

mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
[ -c /dev/console ] && exec </dev/console >/dev/console 2>&1

log() { echo "vcan-guest: $*"; }

off() {
    sync
    poweroff -f
    sleep 5
    echo o >/proc/sysrq-trigger
    sleep 60
}

JOB=
NINEP_OPTS=
for a in $(cat /proc/cmdline); do
    case $a in
        vcan.job=*) JOB=${a#vcan.job=} ;;
        vcan.9p=*) NINEP_OPTS=${a#vcan.9p=} ;;
    esac
done

# Report a fatal error to the host (if the share is up) and power off.
die() {
    log "FATAL: $*"
    if [ -n "$JOB" ] && [ -d "/mnt$JOB" ]; then
        echo "vcan (guest): $*" >>"/mnt$JOB/stderr"
        echo 125 >"/mnt$JOB/rc.tmp" && mv "/mnt$JOB/rc.tmp" "/mnt$JOB/rc"
    fi
    off
}

[ -n "$JOB" ] || die "no vcan.job= on the kernel command line"

# Modules, in dependency order (computed on the host when the cache was built).
while read -r m; do
    [ -n "$m" ] || continue
    insmod "/lib/modules/$m.ko" || log "insmod $m failed"
done </modules.order

opts=trans=virtio,version=9p2000.L,msize=262144
[ -n "$NINEP_OPTS" ] && opts="$opts,$NINEP_OPTS"
mount -t 9p -o "$opts" hostroot /mnt || die "cannot mount the host filesystem over 9p"
[ -d "/mnt$JOB" ] || die "job directory $JOB not visible through 9p"
# The job directory comes through its own uncached 9p export, so CMD's output
# and exit status reach the host at once even if the root share is cached.
mount -t 9p -o trans=virtio,version=9p2000.L,msize=262144 vcanjob "/mnt$JOB" ||
    die "cannot mount the job directory over 9p"
# With a cached root share (VCAN_9P_OPTS=cache=loose), write back within ~1 s.
echo 100 >/proc/sys/vm/dirty_writeback_centisecs
echo 100 >/proc/sys/vm/dirty_expire_centisecs
: >"/mnt$JOB/booted"

mount -t proc proc /mnt/proc || die "mount /proc in chroot failed"
mount -t sysfs sysfs /mnt/sys || die "mount /sys in chroot failed"
mount -t devtmpfs devtmpfs /mnt/dev || die "mount /dev in chroot failed"
mkdir -p /mnt/dev/pts /mnt/dev/shm
mount -t devpts -o gid=5,mode=620,ptmxmode=666 devpts /mnt/dev/pts
mount -t tmpfs -o mode=1777 tmpfs /mnt/dev/shm
ln -sf /proc/self/fd /mnt/dev/fd
ln -sf /proc/self/fd/0 /mnt/dev/stdin
ln -sf /proc/self/fd/1 /mnt/dev/stdout
ln -sf /proc/self/fd/2 /mnt/dev/stderr

hostname vcan-guest
ip link set lo up

# Bring up the requested interfaces (busybox ip, falling back to the host's
# iproute2 inside the chroot).
while read -r i; do
    [ -n "$i" ] || continue
    if ! ip link add dev "$i" type vcan 2>/dev/null; then
        chroot /mnt ip link add dev "$i" type vcan ||
            die "cannot create $i (type vcan)"
    fi
    ip link set "$i" up || die "cannot set $i up"
done <"/mnt$JOB/ifaces"

log "running job"
/bin/busybox env -i /bin/busybox chroot /mnt "$JOB/job.sh" \
    </dev/null >"/mnt$JOB/stdout" 2>"/mnt$JOB/stderr"
rc=$?
log "job exited with $rc"
# With the cached root share (cache=loose) CMD's writes to the host's files
# may still sit in this guest's page cache, and a write the host refuses (its
# disk full, a quota) fails only at writeback, after CMD's write() and close()
# succeeded: the host file is short or empty and CMD exited 0.  Write
# everything back now and ask: syncfs(2) reports a writeback error on the
# share that nobody has seen yet (the kernel keeps one per filesystem, from
# any file, also one written back and closed long ago).  busybox's `sync -f`
# ignores syncfs's status, coreutils' checks it: use the host's (in the
# chroot, by its path: busybox's chroot would run its own applet for "sync").
# Then the run fails: 125 if CMD itself succeeded, else CMD's own status.
cu_sync=
for f in /usr/bin/sync /bin/sync; do
    if [ -z "$cu_sync" ] && chroot /mnt "$f" --version 2>/dev/null | grep -q coreutils; then
        cu_sync=$f
    fi
done
if [ -n "$cu_sync" ]; then
    if ! wb=$(chroot /mnt "$cu_sync" -f / 2>&1); then
        wb=$(echo "$wb" | tr '\n' ' ')
        log "writeback to the host failed: $wb"
        echo "vcan (guest): the host refused some of CMD's writes (${wb% }): files CMD wrote on the host may be short or empty (status 125 if CMD exited 0)" >>"/mnt$JOB/stderr"
        [ "$rc" = 0 ] && rc=125
    fi
else
    sync
    log "no coreutils sync in the chroot: a failed writeback to the host goes unnoticed"
fi
echo "$rc" >"/mnt$JOB/rc.tmp" && mv "/mnt$JOB/rc.tmp" "/mnt$JOB/rc"
off
