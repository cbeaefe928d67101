# Sourced by scripts/_bootstrap.sh: Debian's chromium for the live map's
# browser test (tests/test_live_map_browser.py), installed only when missing.
# Playwright drives it (its Python package comes from pyproject's test extra);
# Playwright's own browser download is never used: the machine may have no
# internet but Debian's mirror, and Debian's chromium is a maintained build.
# Where chromium cannot be installed (not root, no apt-get) it says why in
# MAVCOOP_NO_CHROMIUM, and only then may the test skip under scripts/test.
if ! command -v chromium >/dev/null 2>&1; then
    if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
        echo "bootstrap: installing Debian's chromium (the live map's browser test)"
        if ! { DEBIAN_FRONTEND=noninteractive apt-get update -qq &&
               DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
                   chromium fonts-dejavu-core >/dev/null; }; then
            echo "bootstrap: apt-get could not install chromium: the browser test will fail" >&2
        fi
    else
        export MAVCOOP_NO_CHROMIUM="chromium is missing and $(id -un) cannot apt-get install it here"
        echo "bootstrap: $MAVCOOP_NO_CHROMIUM: the browser test will be skipped"
    fi
fi
