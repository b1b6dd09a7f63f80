#!/usr/bin/env bash
# System packages pushlab needs, on Debian 12 (bookworm) or newer, as root. Idempotent: it changes nothing where
# the system already qualifies.
#
#   libusb-1.0-0                      Open3D fails to import without it
#   Mesa lavapipe >= 24.3, libvulkan1 SAPIEN's renderer on the CPU (Debian 12's own Mesa 22.3 is refused); on
#                                     bookworm it comes from bookworm-backports, added with the URIs already in
#                                     this machine's apt sources (no mirror is named here)
#   python3-venv, git                 the virtual environment and the run manifest's commit
#
# On other systems install the equivalents yourself: libusb 1.0, a Vulkan loader, and either a GPU driver or Mesa's
# lavapipe 24.3 or newer; then run scripts/setup.sh again.
set -euo pipefail

MIN_MESA=24.3

say() { printf 'setup-system: %s\n' "$*"; }

if ! command -v apt-get >/dev/null 2>&1 || [ ! -r /etc/os-release ]; then
  say "not a Debian-family system: install libusb-1.0, a Vulkan loader and a Vulkan driver (GPU, or Mesa lavapipe >= ${MIN_MESA}) yourself."
  exit 0
fi
. /etc/os-release
if [ "${ID:-}" != debian ] && [[ " ${ID_LIKE:-} " != *" debian "* ]]; then
  say "${PRETTY_NAME:-this system} is not Debian: install libusb-1.0, a Vulkan loader and a Vulkan driver (Mesa >= ${MIN_MESA}) yourself."
  exit 0
fi

installed_version() { dpkg-query -W -f='${Status} ${Version}\n' "$1" 2>/dev/null | awk '$3 == "installed" {print $4}'; }
mesa_ok() {
  local v; v=$(installed_version mesa-vulkan-drivers)
  [ -n "$v" ] && dpkg --compare-versions "$v" ge "$MIN_MESA"
}
python_ok() { python3 -c 'import sys, venv, ensurepip; sys.exit(sys.version_info < (3, 11))' >/dev/null 2>&1; }

missing=()
for pkg in libusb-1.0-0 libvulkan1 git; do
  [ -n "$(installed_version "$pkg")" ] || missing+=("$pkg")
done
python_ok || missing+=(python3 python3-venv python3-pip)

if [ ${#missing[@]} -eq 0 ] && mesa_ok; then
  say "system already qualifies (libusb, Vulkan loader, Mesa $(installed_version mesa-vulkan-drivers))."
  exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
  say "needs root to install: ${missing[*]} mesa-vulkan-drivers>=${MIN_MESA}. Run it as root (or with sudo)."
  exit 1
fi

export DEBIAN_FRONTEND=noninteractive
apt-get update -qq

suite_args=()
if [ "${VERSION_CODENAME:-}" = bookworm ]; then
  list=/etc/apt/sources.list.d/pushlab-bookworm-backports.sources
  if [ ! -f "$list" ] && ! grep -rqs 'bookworm-backports' /etc/apt/sources.list /etc/apt/sources.list.d/; then
    # The URIs and key of the stanza that serves bookworm itself (deb822 or one-line format).
    uris=$(awk 'BEGIN{RS="";FS="\n"} /Suites:[^\n]*bookworm([ \n]|$)/ && !/security/ {for(i=1;i<=NF;i++) if ($i ~ /^URIs:/) {sub(/^URIs:[ ]*/,"",$i); print $i; exit}}' \
      /etc/apt/sources.list.d/*.sources 2>/dev/null || true)
    key=$(awk 'BEGIN{RS="";FS="\n"} /Suites:[^\n]*bookworm([ \n]|$)/ && !/security/ {for(i=1;i<=NF;i++) if ($i ~ /^Signed-By:/) {sub(/^Signed-By:[ ]*/,"",$i); print $i; exit}}' \
      /etc/apt/sources.list.d/*.sources 2>/dev/null || true)
    if [ -z "$uris" ] && [ -r /etc/apt/sources.list ]; then
      uris=$(awk '$1 == "deb" && $0 !~ /security/ { for (i = 2; i <= NF; i++) if ($i !~ /^\[/ && $(i+1) == "bookworm") { print $i; exit } }' /etc/apt/sources.list)
    fi
    if [ -z "$uris" ]; then
      say "cannot find the bookworm archive in the apt sources; add bookworm-backports yourself, then run this again."
      exit 1
    fi
    {
      echo "Types: deb"
      echo "URIs: $uris"
      echo "Suites: bookworm-backports"
      echo "Components: main"
      [ -n "$key" ] && echo "Signed-By: $key"
    } > "$list"
    say "added bookworm-backports from $uris"
    apt-get update -qq
  fi
  suite_args=(-t bookworm-backports)
fi

apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
mesa_ok || apt-get install -y -qq --no-install-recommends "${suite_args[@]}" mesa-vulkan-drivers libvulkan1 >/dev/null
if ! mesa_ok; then
  say "Mesa $(installed_version mesa-vulkan-drivers) is older than ${MIN_MESA}: SAPIEN cannot render on the CPU."
  exit 1
fi
say "installed: ${missing[*]:-} mesa-vulkan-drivers $(installed_version mesa-vulkan-drivers)"
