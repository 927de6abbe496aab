"""The web console in a real browser: Debian's Chromium driven by Playwright, against a
real uvicorn, with a real robot bridge (pybullet) run for the plans view.

Every request the page makes is recorded; none may go to another host. Screenshots go
to ``.ci-cache/screenshots/`` (git-ignored; CI keeps it as an artefact folder).
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import quote, urlsplit

import httpx
import pytest
from live_server import LiveServer, running_server
from system_requirements import require_program

from artprof_server.config import Settings

playwright_api = pytest.importorskip("playwright.sync_api")

SCREENSHOTS = Path(__file__).resolve().parents[4] / ".ci-cache" / "screenshots"
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
    "--disable-sync",
]
A = "http://artprof.org/ontology#"
TIMEOUT_MS = 20_000  # generous: the machine is shared; a wait ends as soon as it holds


def detection(label: str, x: float, sec: int, tracking: str) -> dict:
    return {
        "header": {"stamp": {"sec": sec, "nanosec": 0}, "frame_id": "map"},
        "detections": [
            {
                "id": tracking,
                "results": [{"hypothesis": {"class_id": label, "score": 0.93}}],
                "bbox": {
                    "center": {"position": {"x": x, "y": 0.2, "z": 0.8}},
                    "size": {"x": 0.08, "y": 0.08, "z": 0.09},
                },
            }
        ],
    }


@pytest.fixture(scope="module")
def server() -> Iterator[LiveServer]:
    with running_server(Settings(query_time_limit=5.0)) as live:
        yield live


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    chromium = require_program("chromium", "chromium")
    with playwright_api.sync_playwright() as pw:
        launched = pw.chromium.launch(executable_path=chromium, args=CHROMIUM_FLAGS)
        yield launched
        launched.close()


@pytest.fixture
def page(browser, server: LiveServer, request: pytest.FixtureRequest) -> Iterator[object]:
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    context.set_default_timeout(TIMEOUT_MS)
    opened = context.new_page()
    seen: list[str] = []
    opened.on("request", lambda r: seen.append(r.url))
    # requests the page's Content-Security-Policy stopped in the browser: never sent
    stopped: list[str] = []
    opened.on("requestfailed", lambda r: stopped.append(r.url) if r.failure == "csp" else None)
    errors: list[str] = []
    opened.on("pageerror", lambda exc: errors.append(str(exc)))
    yield opened
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    # a parametrised test's id may hold "/" or spaces: one flat file name per test
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", request.node.name)
    opened.screenshot(path=str(SCREENSHOTS / f"{name}.png"), full_page=True)
    context.close()
    own = urlsplit(server.url).netloc
    foreign = [
        u
        for u in seen
        if urlsplit(u).scheme in ("http", "https", "ws", "wss")
        and urlsplit(u).netloc != own
        and u not in stopped
    ]
    assert not foreign, f"the page asked another host: {foreign}"
    assert not errors, f"JavaScript errors: {errors}"


def open_console(page, server: LiveServer, path: str = "/ui/") -> None:
    page.goto(server.url + path)
    page.wait_for_selector("body[data-ready=true]")


def cells(page, selector: str = "#query-results td") -> list[str]:
    return [c.inner_text() for c in page.locator(selector).all()]


def test_root_opens_the_console(page, server: LiveServer) -> None:
    page.goto(server.url + "/")
    page.wait_for_selector("body[data-ready=true]")
    assert urlsplit(page.url).path == "/ui/"
    assert page.title() == "ARTProF console"


def test_type_a_query_and_read_the_table(page, server: LiveServer) -> None:
    open_console(page, server)
    page.fill("#query-text", "member(X-Y, [a-1, b-2, c-3])")
    page.click("#run")
    page.wait_for_selector("#query-results table")
    headers = [h.inner_text() for h in page.locator("#query-results th").all()]
    assert headers == ["X", "Y"]
    assert cells(page) == ["a", "1", "b", "2", "c", "3"]
    assert "3 solution(s)" in page.inner_text("#query-summary")
    # it went into the history, and a click brings it back
    page.fill("#query-text", "")
    page.locator("#history li").first.click()
    assert page.input_value("#query-text") == "member(X-Y, [a-1, b-2, c-3])"


def test_step_an_incremental_query(page, server: LiveServer) -> None:
    open_console(page, server)
    page.fill("#query-text", "between(1, 5, N)")
    page.click("#incremental")
    page.wait_for_function("document.querySelectorAll('#query-results td').length === 1")
    assert cells(page) == ["1"]
    page.click("#next")
    page.wait_for_function("document.querySelectorAll('#query-results td').length === 2")
    assert cells(page) == ["1", "2"]
    page.click("#next10")
    page.wait_for_function("document.querySelectorAll('#query-results td').length === 5")
    assert cells(page) == ["1", "2", "3", "4", "5"]
    page.wait_for_selector("#next[disabled]")
    assert "no more" in page.inner_text("#query-summary")
    # the server closed it: no open query left behind
    assert httpx.delete(server.url + "/queries").json()["finished"] == 0


def test_a_syntax_error_shows_line_and_column(page, server: LiveServer) -> None:
    open_console(page, server)
    page.fill("#query-text", "X = 1,\nmember(Y, [a, b)")
    page.click("#run")
    page.wait_for_selector("#query-error:not([hidden])")
    text = page.inner_text("#query-error")
    assert text.startswith("syntax_error")
    assert re.search(r"at line 2, column \d+", text), text
    assert "member(Y, [a, b)" in text and "^" in text


def test_a_misspelled_predicate_offers_the_one_meant(page, server: LiveServer) -> None:
    open_console(page, server)
    page.fill("#query-text", "rdfs_subclas_of(X, artprof:'Fruit')")
    page.click("#run")
    page.wait_for_selector("#query-error:not([hidden])")
    text = page.inner_text("#query-error")
    assert text.startswith("unknown_predicate: unknown procedure rdfs_subclas_of/2")
    assert "did you mean rdfs_subclass_of/2" in text
    # the suggestion as a button: it mends the query and runs it again
    page.click("#query-error button:text('use rdfs_subclass_of/2')")
    page.wait_for_selector("#query-results table")
    assert page.input_value("#query-text") == "rdfs_subclass_of(X, artprof:'Fruit')"
    assert page.locator("#query-error").is_hidden()
    assert "artprof:Apple" in cells(page)


def test_a_misspelled_class_shows_a_warning(page, server: LiveServer) -> None:
    warning = "warning: artprof:Aple is not mentioned anywhere; did you mean artprof:Apple?"
    open_console(page, server)
    page.fill("#query-text", "rdfs_individual_of(X, artprof:'Aple')")
    page.click("#run")
    page.wait_for_selector("#query-warnings:not([hidden])")
    assert page.inner_text("#query-warnings") == warning
    assert page.inner_text("#query-results") == "false."
    # an incremental query shows the same warning with its solutions
    page.fill("#query-text", "rdfs_subclass_of(X, artprof:'Aple')")
    page.click("#incremental")
    page.wait_for_function("document.querySelectorAll('#query-results td').length === 1")
    assert page.inner_text("#query-warnings") == warning
    # and a query with nothing to warn about clears it. Waited for by its own answer
    # (artprof:Apple, its own subclass): the table of the query before (artprof:Aple) is
    # still on the page, so waiting for "a table" raced the answer on a loaded machine
    # (a clean-clone CI failed so, twice in two days).
    page.fill("#query-text", "rdfs_subclass_of(X, artprof:'Apple')")
    page.click("#run")
    page.wait_for_function(
        "[...document.querySelectorAll('#query-results td')]"
        ".some(td => td.innerText === 'artprof:Apple')"
    )
    playwright_api.expect(page.locator("#query-warnings")).to_be_hidden()


def test_a_query_link_runs_on_load(page, server: LiveServer) -> None:
    sparql = f"SELECT ?fruit WHERE {{ ?fruit <http://www.w3.org/2000/01/rdf-schema#subClassOf> <{A}Fruit> }} ORDER BY ?fruit"
    open_console(page, server, f"/ui/?query={quote(sparql)}&lang=sparql")
    page.wait_for_selector("#query-results table")
    shown = cells(page)
    assert "artprof:Apple" in shown and "artprof:Orange" in shown
    assert page.input_value("#query-lang") == "sparql"
    # and a Prolog link, the way the "Link to this query" anchor builds it
    open_console(page, server, "/ui/?query=" + quote("X is 6 * 7"))
    page.wait_for_function("document.querySelector('#query-results td')?.innerText === '42'")
    href = page.get_attribute("#share", "href")
    assert href is not None and "query=X+is+6+*+7" in href


def test_open_a_class_and_an_instance(page, server: LiveServer) -> None:
    reply = httpx.post(server.url + "/detections", json=detection("apple", 0.4, 1000, "apple_ui"))
    apple = reply.json()["objects"][0]["object"]
    open_console(page, server, "/ui/#browse")
    page.locator(f'li[data-class="{A}Object"]').first.wait_for()
    page.fill("#class-filter", "Apple")  # opens the branches down to the matches
    node = page.locator(f'li[data-class="{A}Apple"]').first
    node.wait_for()
    assert re.search(r"\(1 / 1\)", node.inner_text()), node.inner_text()
    fruit = page.locator(f'li[data-class="{A}Fruit"] > details > summary').first
    assert re.search(r"\(0 / [1-9]\d*\)", fruit.inner_text()), fruit.inner_text()
    node.locator("a.iri").first.click()
    page.wait_for_selector("#instances")
    page.locator("#instances a.iri").first.click()
    page.wait_for_function(
        "iri => document.querySelector('#browse-detail small.mono')?.innerText === iri", arg=apple
    )
    detail = page.inner_text("#browse-detail")
    assert "artprof:latestDetection" in detail
    assert "artprof:trackingId" in detail and "apple_ui" in detail


def test_a_detection_appears_after_a_post(page, server: LiveServer) -> None:
    open_console(page, server, "/ui/#perception")
    page.wait_for_function("document.querySelector('#feed-status').innerText === '(live)'")
    reply = httpx.post(server.url + "/detections", json=detection("cup", 0.9, 2000, "cup_ui"))
    cup = reply.json()["objects"][0]["object"]
    row = page.locator(f'tr[data-object="{cup}"]')
    row.wait_for()
    text = row.inner_text()
    assert "artprof:Cup" in text and "cup" in text and "0.900" in text


@pytest.fixture(scope="module")
def robot_server() -> Iterator[LiveServer]:
    """A server that only the bridge talks to (the other tests post their own apples)."""
    with running_server(Settings(query_time_limit=5.0)) as live:
        yield live


def test_open_a_plans_trace_after_a_scene_ran(
    browser, robot_server: LiveServer, tmp_path: Path
) -> None:
    pytest.importorskip("pybullet")
    from artprof import Prolog
    from artprof_bridge.loop import Bridge
    from artprof_bridge.sim import SimRobot

    robot = SimRobot("scene1")
    try:
        with (
            Prolog(robot_server.url, timeout=30) as client,
            Bridge(client, robot, out_dir=tmp_path) as bridge,
        ):
            result = bridge.run()
    finally:
        robot.close()
    assert result.succeeded, result.reason
    plan_id = result.plans[-1]
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    context.set_default_timeout(TIMEOUT_MS)
    page = context.new_page()
    seen: list[str] = []
    page.on("request", lambda r: seen.append(r.url))
    open_console(page, robot_server, f"/ui/#plans?id={plan_id}")
    trace = page.locator("#trace tbody tr")
    trace.first.wait_for()
    assert trace.count() == len(result.steps) == 3
    first = trace.first.inner_text()
    assert "artprof:PickingUpAnObject" in first and "ok" in first
    # the operator the similarity model chose for the apple, with its similarity
    assert re.search(r"artprof:pickingUp\w+ \(0\.9\d\d\)", first), first
    assert "task step" in first  # why it is in the plan
    trace.first.locator("button").click()
    image = trace.first.locator("img.step")
    image.wait_for()
    page.wait_for_function(
        "img => img.complete && img.naturalWidth > 0", arg=image.element_handle()
    )
    assert page.locator(f"#plan-list a:has-text('{plan_id}')").count() == 1
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SCREENSHOTS / "plan_trace.png"), full_page=True)
    context.close()
    own = urlsplit(robot_server.url).netloc
    assert all(urlsplit(u).netloc == own for u in seen if u.startswith("http")), seen


def test_similarity_ranking_with_its_explanation(page, server: LiveServer) -> None:
    open_console(page, server, "/ui/#similarity")
    page.fill("#sim-object", "artprof:Orange")
    page.fill("#sim-action", "artprof:PickingUpAnObject")
    page.click("#similarity-form button")
    page.wait_for_selector("#ranking table")
    page.wait_for_selector("#explanation table")
    first = page.locator("#ranking tbody tr").first.inner_text()
    assert "1" in first and "yes" in first  # Orange has its own, exact operator
    explanation = page.inner_text("#explanation")
    assert "SIM(artprof:Orange" in explanation and "Eq. 1" in explanation


def test_the_console_asks_for_a_token(browser) -> None:
    from pydantic import SecretStr

    with running_server(Settings(api_token=SecretStr("t0ken"))) as guarded:
        context = browser.new_context()
        context.set_default_timeout(TIMEOUT_MS)
        page = context.new_page()
        page.goto(guarded.url + "/ui/?query=" + quote("X = ok"))
        page.wait_for_selector("#token-dialog[open]")
        page.fill("#token-input", "wrong")
        page.click("#token-form button")
        page.wait_for_selector("#token-dialog[open]")
        assert "refused" in page.inner_text("#token-error")
        page.fill("#token-input", "t0ken")
        page.click("#token-form button")
        page.wait_for_function("document.querySelector('#query-results td')?.innerText === 'ok'")
        context.close()


@pytest.mark.parametrize(
    ("path", "rendered"),
    [
        # Swagger UI draws one block per operation; ReDoc a menu entry per operation
        ("/docs", ".swagger-ui .opblock"),
        ("/redoc", "[role=menuitem], li[data-item-id]"),
    ],
    ids=["docs", "redoc"],
)
def test_the_api_docs_render_without_another_host(
    page, server: LiveServer, path: str, rendered: str
) -> None:
    """Issue 16: /docs was a blank page on a machine without internet (a CDN's assets).
    The page fixture fails the test when any request left this server."""
    page.goto(server.url + path)
    page.wait_for_selector(rendered)
    assert page.locator(rendered).count() > 10
    assert "runQuery" in page.content() or "Run Query" in page.content()
    # ReDoc's footer asks Redocly's CDN for its logo: the docs' policy keeps it in
    policy = httpx.get(server.url + path).headers["content-security-policy"]
    assert "default-src 'self'" in policy and "img-src 'self' data:" in policy
