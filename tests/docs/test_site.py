"""The built docs site: every page renders, the generated references are complete, and a real browser
(headless Chromium driven by Playwright) shows typeset math, working search and the gallery's images, with no
request leaving the machine (the site must work offline)."""
from __future__ import annotations

import functools
import html
import html.parser
import http.server
import json
import re
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from .conftest import chromium_or_skip

GALLERY = ["plot_relaxation", "plot_four_models", "plot_sweep", "plot_restart", "plot_pandas"]
PAGES = ["index", "getting-started", "user-guide", "models", "numerics", "lold", "api", "extending",
         "reference/config", "reference/cli", "reference/api", "validation/index", "validation/paper_results",
         "development", "auto_examples/index"] + [f"auto_examples/{g}" for g in GALLERY]


def test_every_page_and_gallery_image_is_built(site: Path):
    for page in PAGES:
        assert (site / f"{page}.html").is_file(), page
    for g in GALLERY:  # the examples ran during the build: their figures are in the site
        images = list((site / "_images").glob(f"sphx_glr_{g}_*.png"))
        assert images, f"no figure of {g} in _images/"
        assert all(p.stat().st_size > 5000 for p in images), g
    assert (site / "_static" / "mathjax" / "tex-svg-full.js").is_file()


def test_no_page_refers_to_the_network(site: Path):
    """Scripts, styles and images are all local (links to other sites would be allowed, but there are none to
    resources)."""
    pattern = re.compile(r'<(?:script|link|img)[^>]+(?:src|href)="(https?:)?//', re.I)
    for f in site.rglob("*.html"):
        assert not pattern.search(f.read_text(errors="replace")), f


@pytest.fixture(scope="module")
def server(site: Path):
    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    handler = functools.partial(Quiet, directory=str(site))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()


@pytest.fixture(scope="module")
def browser():
    exe = chromium_or_skip()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, headless=True, args=[
            "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
            "--disable-component-update", "--disable-sync"])
        yield b
        b.close()


@pytest.fixture
def page(browser, server):
    ctx = browser.new_context()
    pg = ctx.new_page()
    pg.errors, pg.foreign = [], []
    pg.on("pageerror", lambda e: pg.errors.append(str(e)))
    pg.on("console", lambda m: pg.errors.append(m.text) if m.type == "error" else None)
    pg.on("request", lambda r: None if r.url.startswith((server, "data:", "blob:")) else pg.foreign.append(r.url))
    yield pg
    ctx.close()


def test_pages_render_with_typeset_math(page, server):
    for name in ["index", "getting-started", "models", "numerics", "lold", "reference/config", "reference/api"]:
        resp = page.goto(f"{server}/{name}.html", wait_until="load")
        assert resp.ok, name
        assert page.locator("article h1").first.inner_text().strip(), name
        if name in ("models", "numerics"):  # the pages written with TeX math
            # MathJax loaded and its first typesetting pass done (the promise resolves to undefined: map it to true)
            page.wait_for_function("() => window.MathJax && MathJax.startup && MathJax.startup.promise"
                                   " && MathJax.startup.promise.then(() => true)", timeout=30000)
            n = page.locator("mjx-container").count()
            assert n > 20, f"{name}: {n} typeset formulas"
            assert page.locator("mjx-merror").count() == 0, f"{name}: MathJax reports TeX errors"
        assert not page.errors, f"{name}: {page.errors}"
    assert not page.foreign, f"requests that leave the machine: {page.foreign}"


def test_search_finds_pages(page, server):
    page.goto(f"{server}/search.html?q=pressure+jump", wait_until="load")
    results = page.locator("#search-results li, ul.search li")
    results.first.wait_for(timeout=20000)
    links = [results.nth(i).locator("a").first.get_attribute("href") for i in range(results.count())]
    assert any("numerics" in h or "models" in h for h in links), links
    page.goto(f"{server}/search.html?q=vtk_subdivision", wait_until="load")
    page.locator("#search-results li, ul.search li").first.wait_for(timeout=20000)
    assert "reference/config" in page.locator("#search-results, ul.search").first.inner_html()
    assert not page.errors and not page.foreign


def test_gallery_images_load(page, server):
    page.goto(f"{server}/auto_examples/index.html", wait_until="load")
    thumbs = page.locator(".sphx-glr-thumbcontainer")
    assert thumbs.count() == len(GALLERY)
    for g in GALLERY:
        page.goto(f"{server}/auto_examples/{g}.html", wait_until="load")
        imgs = page.locator("img.sphx-glr-single-img, img.sphx-glr-multi-img")
        assert imgs.count() >= 1, g
        widths = page.eval_on_selector_all("img.sphx-glr-single-img, img.sphx-glr-multi-img",
                                           "els => els.map(e => e.complete ? e.naturalWidth : 0)")
        assert min(widths) > 100, (g, widths)
    assert not page.errors and not page.foreign


class _Keys(html.parser.HTMLParser):
    """The texts of the first cell of every table row (the keys)."""

    def __init__(self):
        super().__init__()
        self.keys, self._cell, self._col = [], None, 0

    def handle_starttag(self, tag, attrs):
        if tag == "tr":
            self._col = 0
        elif tag == "td":
            self._col += 1
            self._cell = [] if self._col == 1 else None

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None:
            self.keys.append("".join(self._cell).strip())
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


@functools.cache
def _schema() -> dict:
    """``{"keys": every key the config accepts with its default, "models": each model's JSON schema}``, from
    pydantic's JSON schema walked by ``schema_keys.py`` in a fresh interpreter: the registry there holds the models
    the docs build sees (tests in this session register plugin models of their own)."""
    proc = subprocess.run([sys.executable, str(Path(__file__).with_name("schema_keys.py"))], capture_output=True,
                          text=True, check=True, timeout=300)
    return json.loads(proc.stdout)


def test_config_reference_lists_exactly_the_schema(site: Path):
    parser = _Keys()
    parser.feed((site / "reference" / "config.html").read_text())
    on_page = {k for k in parser.keys if re.fullmatch(r"[a-z_]+(\.[a-z_A-Z0-9]+(\[\])?)+", k)}
    schema = _schema()["keys"]
    assert set(schema) - on_page == set(), "keys missing from the config reference"
    assert on_page - set(schema) == set(), "keys on the config reference the schema does not accept"


def _shown(default) -> str:
    if isinstance(default, bool):
        return str(default).lower()
    return f'"{default}"' if isinstance(default, str) else str(default)


def test_config_reference_defaults_match_the_schema(site: Path):
    """Each key's default on the page is the schema's; a model parameter has one row per model declaring it."""
    text = (site / "reference" / "config.html").read_text()
    rows = re.findall(r"<tr[^>]*>\s*<td[^>]*><p><code[^>]*><span class=\"pre\">([^<]+)</span></code></p></td>(.*?)</tr>",
                      text, re.S)
    cells: dict[str, list[list[str]]] = {}
    for k, rest in rows:
        cells.setdefault(k, []).append(
            [html.unescape(re.sub(r"<[^>]+>", "", c)).strip() for c in re.findall(r"<td[^>]*>(.*?)</td>", rest, re.S)])
    checked = 0
    for key, default in _schema()["keys"].items():
        if key.startswith("model.") or default in ("<none>", None) or isinstance(default, (dict, list)):
            continue
        (row,) = cells[key]
        assert row[1] in (_shown(default), repr(default)), (key, row[1], default)
        checked += 1
    for name, schema in _schema()["models"].items():
        for key, prop in schema["properties"].items():
            if key == "name":
                continue
            shown = {r[2] for r in cells[f"model.{key}"]}      # key | symbol | type | default | …
            assert _shown(prop["default"]) in shown or repr(prop["default"]) in shown, (name, key, shown)
            checked += 1
    assert checked > 50


def test_cli_reference_lists_every_command_and_option(site: Path):
    import typer

    from lipidflow.cli import app

    text = (site / "reference" / "cli.html").read_text()
    group = typer.main.get_command(app)
    for name, cmd in group.commands.items():
        assert f"lipidflow {name}" in text, name
        for p in cmd.params:
            for opt in p.opts:
                if opt.startswith("-"):
                    assert opt in text, (name, opt)
