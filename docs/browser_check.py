"""Open the built documentation site (and a reproduction report) in headless Chromium and check it.

Every page of the site is loaded from a local HTTP server (127.0.0.1, nothing else is reached:
any request elsewhere is blocked and counted as a failure, so the site is known to work offline).
On every page:

* it loads (HTTP 200) with no console error, no uncaught script error, no failed request and no
  response of 400 or more for anything it loads (style sheets, scripts, fonts, images);
* every image has loaded and has a size (``naturalWidth > 0``);
* every internal link resolves: its target file exists, and its ``#fragment``, if any, is an
  ``id`` on the target page;
* where the page has math, MathJax has typeset every formula (an ``mjx-container`` in each
  ``.math`` element) without a TeX error (``mjx-merror``).

Usage::

    python docs/browser_check.py [--site docs/_build/html] [--report DIR/report.html]
                                 [--chromium /usr/bin/chromium] [--screenshots DIR] [--require]

Needs Playwright (``pip install playwright``; never ``playwright install``: it drives the system's
Chromium, Debian's ``chromium`` package). Where either is missing the check is skipped with a
message and exit code 0, or exit code 1 with ``--require``. Exit code 1 if any check fails.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import http.server
import os
import shutil
import sys
import tempfile
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urldefrag, urljoin, urlparse

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
#: Folders of the site that hold assets, not pages.
ASSET_FOLDERS = ("_static", "_sources", "_images", "_downloads")
PAGE_TIMEOUT_MS = 30_000


@dataclass
class Report:
    pages: int = 0
    images: int = 0
    links: int = 0
    math_pages: int = 0
    formulas: int = 0
    problems: list[str] = field(default_factory=list)

    def add(self, where: str, what: str) -> None:
        self.problems.append(f"{where}: {what}")


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format, *args):  # noqa: A002 - the base class's name
        pass


@contextlib.contextmanager
def serve(root: Path):
    """An HTTP server for ``root`` on 127.0.0.1 (a free port), in a thread."""
    handler = functools.partial(_QuietHandler, directory=str(root))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()


def find_chromium(explicit: str | None) -> str | None:
    for candidate in (explicit, os.environ.get("AEROHARVEST_CHROMIUM"), *CHROMIUM_NAMES):
        if candidate:
            path = shutil.which(candidate) or (candidate if Path(candidate).is_file() else None)
            if path:
                return path
    return None


def _local_path(root: Path, base: str, url: str) -> Path | None:
    """The file a same-site URL names (a folder means its index.html), or None if external."""
    if not url.startswith(base):
        return None
    relative = unquote(urlparse(url).path)[len(urlparse(base).path) :]
    path = root / relative
    return path / "index.html" if (relative == "" or path.is_dir()) else path


_PAGE_SCRIPT = """
async () => {
  const images = [...document.images];
  await Promise.all(images.map(img => {
    img.loading = "eager";
    return img.decode().then(() => true, () => false);
  }));
  const mathNodes = [...document.querySelectorAll(".math")];
  let mathjax = "none";
  if (mathNodes.length) {
    if (window.MathJax && window.MathJax.startup && window.MathJax.startup.promise) {
      await window.MathJax.startup.promise;
      mathjax = "ready";
    } else {
      mathjax = "missing";
    }
  }
  return {
    images: images.map(img => ({src: img.currentSrc || img.src, complete: img.complete,
                                width: img.naturalWidth})),
    links: [...document.querySelectorAll("a[href]")].map(a => a.href),
    ids: [...document.querySelectorAll("[id]")].map(e => e.id)
         .concat([...document.querySelectorAll("a[name]")].map(e => e.name)),
    math: mathNodes.length,
    typeset: mathNodes.filter(e => e.querySelector("mjx-container")).length,
    untypeset: mathNodes.filter(e => !e.querySelector("mjx-container"))
                        .slice(0, 3).map(e => e.textContent.slice(0, 60)),
    merror: document.querySelectorAll("mjx-merror").length,
    mathjax: mathjax,
  };
}
"""


def _pages_on_disk(root: Path, base: str) -> list[str]:
    """The URL of every page of the site under ``root`` (not those in asset folders), sorted."""
    return [
        urljoin(base, path.relative_to(root).as_posix())
        for path in sorted(root.rglob("*.html"))
        if not any(part in ASSET_FOLDERS for part in path.relative_to(root).parts)
    ]


def _open_page(context, events: list[str]):
    """A new page of ``context`` that appends to ``events`` every console error, uncaught script
    error, failed request and response of 400 or more."""
    page = context.new_page()
    page.on(
        "console",
        lambda m: events.append(f"console {m.type}: {m.text}") if m.type == "error" else None,
    )
    page.on("pageerror", lambda e: events.append(f"script error: {e}"))
    page.on("requestfailed", lambda r: events.append(f"request failed: {r.url} ({r.failure})"))
    page.on(
        "response",
        lambda r: events.append(f"HTTP {r.status}: {r.url}") if r.status >= 400 else None,
    )
    return page


def _load(page, url: str, timeout_ms: int = PAGE_TIMEOUT_MS):
    """Load ``url`` in ``page`` and run the page script on it: ``(response, result)``."""
    response = page.goto(url, wait_until="load", timeout=timeout_ms)
    result = page.evaluate(_PAGE_SCRIPT)
    # let what the page loads late (MathJax's fonts) finish before the next page, so
    # that leaving it does not abort a request that belongs to it
    page.evaluate("document.fonts.ready.then(() => true)")
    page.wait_for_load_state("networkidle", timeout=timeout_ms)
    return response, result


def _load_patiently(page, url: str, events: list[str]):
    """:func:`_load`, once more with twice the time if the first attempt timed out.

    A shared machine under load can take longer than :data:`PAGE_TIMEOUT_MS` to settle a page;
    a page that still does not load in the second attempt is a finding.
    """
    try:
        return _load(page, url)
    except Exception as exc:  # noqa: BLE001 - Playwright's TimeoutError, by its name
        if type(exc).__name__ != "TimeoutError":
            raise
    events.clear()
    return _load(page, url, 2 * PAGE_TIMEOUT_MS)


def _check_images(report: Report, where: str, images: list[dict]) -> None:
    """Every image of a page has loaded and has a size."""
    for image in images:
        report.images += 1
        if not image["complete"] or image["width"] == 0:
            report.add(where, f"image not shown: {image['src']}")


def _check_math(report: Report, where: str, result: dict) -> None:
    """Where a page has math, MathJax has loaded and typeset every formula without a TeX error."""
    if not result["math"]:
        return
    report.math_pages += 1
    report.formulas += result["math"]
    if result["mathjax"] != "ready":
        report.add(where, "MathJax did not load")
    elif result["typeset"] != result["math"] or result["merror"]:
        report.add(
            where,
            f"math not typeset: {result['typeset']} of {result['math']} "
            f"formulas, {result['merror']} TeX errors; e.g. {result['untypeset']}",
        )


def _check_page(report: Report, where: str, response, events: list[str], result: dict) -> None:
    """A loaded page: HTTP 200, none of the ``events`` its loading gave, its images, its math."""
    report.pages += 1
    if response is None or response.status != 200:
        report.add(where, f"HTTP {None if response is None else response.status}")
    for event in dict.fromkeys(events):
        report.add(where, event)
    _check_images(report, where, result["images"])
    _check_math(report, where, result)


def _check_links(
    report: Report,
    root: Path,
    base: str,
    links: list[tuple[str, str]],
    ids: dict[str, set[str]],
) -> None:
    """Every internal link's target file exists, and its fragment, if any, is an ``id`` on the
    target page (among the ``ids`` of the pages visited)."""
    for where, href in links:
        report.links += 1
        target, fragment = urldefrag(href)
        path = _local_path(root, base, target)
        if path is None or not path.is_file():
            report.add(where, f"broken link: {href}")
            continue
        if fragment and path.suffix == ".html":
            key = target if target in ids else urljoin(base, path.relative_to(root).as_posix())
            if key in ids and unquote(fragment) not in ids[key]:
                report.add(where, f"link to a missing anchor: {href}")


def check_pages(
    context,
    root: Path,
    base: str,
    start: list[str],
    report: Report,
    label: str,
    crawl: bool,
    screenshots: Path | None,
) -> None:
    """Visit ``start`` (and, if ``crawl``, every page reachable from it and every page on disk)."""
    queue = deque(start)
    if crawl:
        queue.extend(_pages_on_disk(root, base))
    seen: set[str] = set()
    ids: dict[str, set[str]] = {}
    links: list[tuple[str, str]] = []
    events: list[str] = []
    page = _open_page(context, events)
    while queue:
        url = urldefrag(queue.popleft())[0]
        if url in seen:
            continue
        seen.add(url)
        where = f"{label} {url[len(base) :] or 'index.html'}"
        events.clear()
        try:
            response, result = _load_patiently(page, url, events)
        except Exception as exc:  # noqa: BLE001 - any failure to load is the finding
            report.add(where, f"did not load: {exc}")
            continue
        _check_page(report, where, response, events, result)
        ids[url] = set(result["ids"])
        for href in result["links"]:
            if href.startswith(base):
                links.append((where, href))
                target = urldefrag(href)[0]
                if crawl and target.endswith(".html") and target not in seen:
                    queue.append(target)
        if screenshots is not None:
            name = (url[len(base) :] or "index.html").replace("/", "__")
            page.screenshot(path=str(screenshots / f"{label}__{name}.png"), full_page=True)
    page.close()
    _check_links(report, root, base, links, ids)


def run(
    site: Path | None, report_html: Path | None, chromium: str, screenshots: Path | None
) -> Report:
    from playwright.sync_api import sync_playwright

    result = Report()
    with sync_playwright() as playwright, tempfile.TemporaryDirectory() as profile:
        context = playwright.chromium.launch_persistent_context(
            profile, executable_path=chromium, headless=True, args=CHROMIUM_ARGS
        )

        def local_only(route):
            host = urlparse(route.request.url).hostname
            if route.request.url.startswith(("data:", "blob:", "about:")) or host == "127.0.0.1":
                route.continue_()
            else:
                result.add("network", f"request outside this machine blocked: {route.request.url}")
                route.abort()

        context.route("**/*", local_only)
        try:
            if site is not None:
                with serve(site) as base:
                    check_pages(
                        context,
                        site,
                        base,
                        [base + "index.html"],
                        result,
                        "site",
                        True,
                        screenshots,
                    )
            if report_html is not None:
                with serve(report_html.parent) as base:
                    check_pages(
                        context,
                        report_html.parent,
                        base,
                        [base + report_html.name],
                        result,
                        "report",
                        False,
                        screenshots,
                    )
        finally:
            context.close()
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--site", type=Path, default=Path(__file__).parent / "_build" / "html")
    parser.add_argument("--no-site", action="store_true", help="Check only --report.")
    parser.add_argument("--report", type=Path, default=None, help="A report.html to check too.")
    parser.add_argument("--chromium", default=None, help="The Chromium executable.")
    parser.add_argument("--screenshots", type=Path, default=None, help="Save a PNG of each page.")
    parser.add_argument(
        "--require",
        action="store_true",
        help="Fail (exit 1) instead of skipping where Chromium or Playwright is missing.",
    )
    args = parser.parse_args(argv)
    skip_code = 1 if args.require else 0
    skipped = "FAILED (--require)" if args.require else "SKIPPED"
    chromium = find_chromium(args.chromium)
    if chromium is None:
        print(
            f"browser check {skipped}: no Chromium found (install Debian's chromium package, "
            "or give --chromium PATH)"
        )
        return skip_code
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        print(f'browser check {skipped}: Playwright is not installed (pip install ".[dev]")')
        return skip_code
    site = None if args.no_site else args.site.resolve()
    if site is not None and not (site / "index.html").is_file():
        print(
            f"browser check FAILED: no built site at {site} (build it first: "
            "sphinx-build -W -b html docs docs/_build/html)"
        )
        return 1
    if args.report is not None and not args.report.is_file():
        print(f"browser check FAILED: no report at {args.report}")
        return 1
    if args.screenshots is not None:
        args.screenshots.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    report = run(site, args.report.resolve() if args.report else None, chromium, args.screenshots)
    print(
        f"browser check ({chromium}, {time.perf_counter() - started:.1f} s): "
        f"{report.pages} pages, {report.images} images, {report.links} internal links, "
        f"{report.formulas} formulas on {report.math_pages} pages"
    )
    if report.problems:
        print(f"browser check FAILED: {len(report.problems)} problems")
        for problem in report.problems:
            print("  " + problem)
        return 1
    print(
        "browser check passed: every page loaded without console errors, every image and "
        "internal link resolved, all math typeset"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
