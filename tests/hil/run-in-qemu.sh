#!/bin/sh
# Runs test commands where a vcan interface exists: inside a Debian kernel booted under qemu (TCG),
# because the CI machine's own kernel has no CAN (socket(PF_CAN) -> EAFNOSUPPORT).
#
# Usage: run-in-qemu.sh [--timeout SECONDS] [--kernel VMLINUZ] [--fd] [--keep] [--smp N]
#                       --bin FILE [--bin FILE ...] [--file FILE ...]
#                       --run 'COMMAND' [--run 'COMMAND' ...]
#
# Builds a busybox initramfs holding the given binaries (in /bin) and every shared library they need
# (found with ldd), plus the kernel's own CAN modules (can, can-raw, can-dev, vcan, loaded with
# modprobe from a copy of the kernel's modules tree); --file copies a data file (a config) to
# /data/<its name>. The guest creates vcan0 (mtu 72 with --fd;
# the default is also FD-capable as vcan accepts both), runs each --run command in order with
# /bin on PATH and prints a marker line "TROCAR_HIL_EXIT=<rc>" that this script parses; the exit
# code of the first failing command (or 0) becomes this script's exit code. No network device,
# no host file system: the guest sees only what is in the initramfs.
#
# The guest's timing needs both host cores (TCG), also the one a background job idles on: with
# TROCAR_PAUSE_PGID set (tools/test.sh sets it to its sanitizer build phase), that process group
# is stopped while the guest runs and continued when this script ends.
set -eu

timeout_s=240
kernel=""
keep=0
fd=1
smp=2
bins=""
files=""
runs_file=$(mktemp)
work=$(mktemp -d)
pause_pgid=${TROCAR_PAUSE_PGID:-}  # signalled as "-PGID" (dash's kill reads "--" as a pid)
cleanup() {
  rm -f "$runs_file"
  if [ "$keep" -eq 0 ]; then rm -rf "$work"; else echo "run-in-qemu: kept $work" >&2; fi
  if [ -n "$pause_pgid" ]; then kill -CONT "-$pause_pgid" 2>/dev/null || true; fi
}
trap cleanup EXIT INT TERM
if [ -n "$pause_pgid" ] && kill -STOP "-$pause_pgid" 2>/dev/null; then
  echo "run-in-qemu: stopped process group $pause_pgid (background work) while the guest runs" >&2
fi

while [ $# -gt 0 ]; do
  case "$1" in
    --timeout) timeout_s=$2; shift 2 ;;
    --kernel) kernel=$2; shift 2 ;;
    --bin) bins="$bins $2"; shift 2 ;;
    --file) files="$files $2"; shift 2 ;;
    --run) printf '%s\n' "$2" >>"$runs_file"; shift 2 ;;
    --classic) fd=0; shift ;;
    --smp) smp=$2; shift 2 ;;
    --keep) keep=1; shift ;;
    *) echo "run-in-qemu: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
[ -s "$runs_file" ] || { echo "run-in-qemu: nothing to run (--run 'COMMAND')" >&2; exit 2; }

if [ -z "$kernel" ]; then
  kernel=$(ls /boot/vmlinuz-* 2>/dev/null | sort -V | tail -n 1)
fi
[ -r "$kernel" ] || { echo "run-in-qemu: no kernel (install linux-image-amd64): '$kernel'" >&2; exit 2; }
kver=${kernel##*/vmlinuz-}
moddir=/lib/modules/$kver
[ -r "$moddir/modules.dep" ] || { echo "run-in-qemu: no modules for $kver in $moddir" >&2; exit 2; }
busybox=$(command -v busybox) || { echo "run-in-qemu: busybox-static is not installed" >&2; exit 2; }
qemu=$(command -v qemu-system-x86_64) || { echo "run-in-qemu: qemu-system-x86 is not installed" >&2; exit 2; }

root=$work/root
mkdir -p "$root/bin" "$root/dev" "$root/proc" "$root/sys" "$root/tmp" "$root/etc" "$root/lib/modules/$kver"
cp "$busybox" "$root/bin/busybox"
for applet in sh mount modprobe insmod ip poweroff echo cat sleep timeout kill ps ls; do
  ln -sf busybox "$root/bin/$applet"
done

# Binaries and their shared libraries, at the same absolute paths (so the ELF interpreter is found).
copy_with_path() {
  mkdir -p "$root$(dirname "$1")"
  cp -L "$1" "$root$1"
}
for b in $bins; do
  [ -x "$b" ] || { echo "run-in-qemu: not an executable: $b" >&2; exit 2; }
  cp -L "$b" "$root/bin/$(basename "$b")"
  for lib in $(ldd "$b" 2>/dev/null | awk '/=> \//{print $3} /^[[:space:]]*\//{print $1}'); do
    [ -e "$root$lib" ] || copy_with_path "$lib"
  done
done

mkdir -p "$root/data"
for f in $files; do
  [ -r "$f" ] || { echo "run-in-qemu: cannot read --file $f" >&2; exit 2; }
  cp -L "$f" "$root/data/$(basename "$f")"
done

# The CAN modules and their dependencies, as listed by the kernel's own modules.dep.
modules_needed=""
add_module() {  # $1: path relative to $moddir
  case " $modules_needed " in *" $1 "*) return ;; esac
  deps=$(grep "^$1:" "$moddir/modules.dep" | cut -d: -f2)
  for d in $deps; do add_module "$d"; done
  modules_needed="$modules_needed $1"
}
for name in vcan can-raw; do
  path=$(grep -E "/$name\.ko(\.[a-z]+)?:" "$moddir/modules.dep" | head -n 1 | cut -d: -f1)
  [ -n "$path" ] || { echo "run-in-qemu: module $name not found in $moddir" >&2; exit 2; }
  add_module "$path"
done
: >"$root/lib/modules/$kver/modules.dep"
for m in $modules_needed; do
  mkdir -p "$root/lib/modules/$kver/$(dirname "$m")"
  cp "$moddir/$m" "$root/lib/modules/$kver/$m"
  grep "^$m:" "$moddir/modules.dep" >>"$root/lib/modules/$kver/modules.dep"
done
printf '%s\n' $modules_needed >"$root/etc/modules-in-order"

cp "$runs_file" "$root/etc/hil-commands"
mtu=16
[ "$fd" -eq 1 ] && mtu=72
cat >"$root/init" <<EOF
#!/bin/sh
export PATH=/bin
mount -t devtmpfs dev /dev
exec </dev/console >/dev/console 2>&1
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t tmpfs tmp /tmp
for m in \$(cat /etc/modules-in-order); do
  modprobe "\$(basename "\$m" .ko)" 2>/dev/null || insmod "/lib/modules/$kver/\$m" || echo "insmod \$m failed"
done
ip link set lo up
ip link add dev vcan0 type vcan && ip link set vcan0 mtu $mtu && ip link set vcan0 up
ip link add dev vcan1 type vcan && ip link set vcan1 mtu $mtu && ip link set vcan1 up
rc=0
while IFS= read -r cmd; do
  echo "TROCAR_HIL_RUN: \$cmd"
  sh -c "\$cmd"
  r=\$?
  echo "TROCAR_HIL_STEP_EXIT=\$r"
  if [ \$r -ne 0 ] && [ \$rc -eq 0 ]; then rc=\$r; fi
done </etc/hil-commands
echo "TROCAR_HIL_EXIT=\$rc"
poweroff -f
EOF
chmod +x "$root/init"

(cd "$root" && find . | cpio -o -H newc --quiet | gzip -1) >"$work/initramfs.gz"

log=$work/console.log
# The guest's CPUs are host threads: raise them above ordinary host work (builds, other tests)
# where we may (root: nice -10), as one does for a HIL simulator; TCG stalls of tens of ms
# otherwise reach the real-time loops inside the guest. Without the privilege, run as is.
prio=""
if nice -n -10 true 2>/dev/null && [ "$(nice -n -10 nice)" = "-10" ]; then prio="nice -n -10"; fi
start=$(date +%s)
set +e
# shellcheck disable=SC2086  # $prio is a command prefix or empty
timeout --kill-after=10 "$timeout_s" $prio "$qemu" -accel tcg -cpu max -m 1024 -smp "$smp" -nographic -no-reboot \
  -nic none -kernel "$kernel" -initrd "$work/initramfs.gz" \
  -append "console=ttyS0 quiet loglevel=3 panic=-1 rdinit=/init" </dev/null 2>&1 | tr -d '\r' | tee "$log"
set -e
elapsed=$(( $(date +%s) - start ))
rc_line=$(grep -a '^TROCAR_HIL_EXIT=' "$log" | tail -n 1 || true)
if [ -z "$rc_line" ]; then
  echo "run-in-qemu: no exit marker after ${elapsed}s (timeout ${timeout_s}s, kernel $kver): guest did not finish" >&2
  exit 124
fi
rc=${rc_line#TROCAR_HIL_EXIT=}
echo "run-in-qemu: guest finished in ${elapsed}s with exit code $rc" >&2
exit "$rc"
