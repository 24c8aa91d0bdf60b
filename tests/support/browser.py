"""A real headless Chromium (Debian's `chromium`) driven by Playwright, for
the tests of pages (the live view). Playwright's own browser download is not
used: it starts the system browser. Without it, the tests skip naming the
package (.ci/apt/browser.txt)."""

import shutil
import tempfile

import pytest

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
# a closed network and no GPU: without these the browser waits on services it cannot reach
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync"]
TIMEOUT_MS = 90_000  # a shared 2-core machine can take long to render a page


def chromium():
    """(playwright, browser) or a pytest skip that names what is missing."""
    if not shutil.which("chromium"):
        pytest.skip("needs the Debian package chromium (.ci/apt/browser.txt): apt-get install chromium")
    from orchestration.live.server import missing_library

    if (why := missing_library()) is not None:
        pytest.skip(f"needs npm (Debian package npm, or Node.js's): {why}")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("needs the Python package playwright (requirements.txt)")
    pw = sync_playwright().start()
    profile = tempfile.mkdtemp(prefix="cosim-chromium-")
    context = pw.chromium.launch_persistent_context(profile, executable_path=CHROMIUM, headless=True, args=FLAGS,
                                                    viewport={"width": 1400, "height": 1000})
    context.set_default_timeout(TIMEOUT_MS)
    return pw, context, profile


def close(pw, context, profile):
    context.close()
    pw.stop()
    shutil.rmtree(profile, ignore_errors=True)


def shown_values(page):
    """{variable: (value text, unit)} of the page's table of latest values."""
    rows = page.eval_on_selector_all(
        "#latest tr[data-name]",
        "rows => rows.map(r => [r.dataset.name, r.querySelector('.value').textContent, "
        "r.querySelector('.unit').textContent])")
    return {name: (value, unit) for name, value, unit in rows}


def plot_columns(page, group):
    """The columns (c0 = time, c<j> = column j) plot group `group` of the page shows now."""
    return page.evaluate("g => window.cosim.columns(g)", group)


def plot_names(page):
    """The names of the page's figures (plot-<group title>-<k>)."""
    return page.evaluate("() => window.cosim.plots")
