#!/usr/bin/env bash
# System libraries creaselab's wheels need on Debian: open3d loads libusb-1.0 and
# libgomp; OpenCV-headless and matplotlib need nothing more.  Installs only what is
# missing, and only where it can (root with apt-get); otherwise it says what to install.
set -euo pipefail
need=()
for lib in libusb-1.0.so.0:libusb-1.0-0 libgomp.so.1:libgomp1; do
  so=${lib%%:*}; pkg=${lib##*:}
  ldconfig -p 2>/dev/null | grep -q "$so" || need+=("$pkg")
done
[ ${#need[@]} -eq 0 ] && exit 0
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
  echo "installing system libraries: ${need[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y -qq "${need[@]}" >/dev/null 2>&1 || { apt-get update -qq >/dev/null && apt-get install -y -qq "${need[@]}" >/dev/null; }
else
  echo "warning: please install the system packages: ${need[*]} (Debian names)" >&2
fi
