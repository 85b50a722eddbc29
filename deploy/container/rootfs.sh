#!/usr/bin/env bash
# The image's whole file system, from a built datagrace binary: the binary, /bin/sh (dash:
# the Kubernetes Jobs' commands are shell one-liners), the shared libraries `ldd` names
# for the two, and a passwd/group naming the non-root user 10001 the image runs as.
#
# usage: rootfs.sh DATAGRACE_BINARY OUT_DIR
set -euo pipefail
bin=$1 out=$2
mkdir -p "$out"/usr/local/bin "$out"/bin "$out"/etc "$out"/data "$out"/tmp
chmod 1777 "$out"/tmp
install -m 755 --strip "$bin" "$out"/usr/local/bin/datagrace
install -m 755 /bin/dash "$out"/bin/sh
for lib in $(ldd "$bin" /bin/dash | awk '$2 == "=>" && $3 ~ /^\// { print $3 } $1 ~ /^\// && $1 !~ /:$/ { print $1 }' | sort -u); do
  mkdir -p "$out/$(dirname "$lib")"
  cp -L "$lib" "$out/$lib"
done
echo 'datagrace:x:10001:10001:datagrace:/data:/bin/sh' >"$out"/etc/passwd
echo 'datagrace:x:10001:' >"$out"/etc/group
chown 10001:10001 "$out"/data
