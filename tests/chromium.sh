# Sourced by the scripts that drive headless Chromium (tests/npm.sh, tests/browser/serve-page.sh):
# sets and exports CHROMIUM (default /usr/bin/chromium), installing Debian's chromium with
# apt-get when it is missing and this runs as root; otherwise stops with what to do.
CHROMIUM=${CHROMIUM:-/usr/bin/chromium}
if [ ! -x "$CHROMIUM" ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "== installing chromium (apt-get)"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium
  else
    echo "$0 needs Chromium at $CHROMIUM: install it (apt-get install chromium, as root) or set CHROMIUM=/path/to/chromium" >&2
    exit 1
  fi
fi
export CHROMIUM
