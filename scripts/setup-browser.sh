#!/usr/bin/env bash
# Debian's chromium (Playwright's browser, and the home of SwiftShader, the software Vulkan
# driver Dawn uses in Node) and the Vulkan loader, installed with apt-get when missing.
# Exits 2 when they are missing and cannot be installed (not root, or no apt-get).
set -euo pipefail
need=()
[[ -e /usr/lib/x86_64-linux-gnu/libvulkan.so.1 ]] || need+=(libvulkan1)
[[ -x /usr/bin/chromium && -e /usr/lib/chromium/vk_swiftshader_icd.json ]] || need+=(chromium)
((${#need[@]})) || exit 0
if [[ $(id -u) == 0 ]] && command -v apt-get > /dev/null; then
  echo "setup-browser: apt-get install ${need[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq > /dev/null
  apt-get install -y -qq --no-install-recommends "${need[@]}" > /dev/null
else
  echo "setup-browser: ${need[*]} missing and cannot be installed here (needs root and apt-get)" >&2
  exit 2
fi
