"""heli_dashboard in Debian's Chromium against the running realtime graph (real DDS, real
browser, no mocks). One graph for the module; the tests run in this order:

1. the page shows the loop live (pitch approaching 1 rad, read from the page's own data),
   sent >= 20 frames per second and drawing (the rate Chromium draws is printed: it is the
   browser's CPU), with samples arriving within 100 ms of their publication (p95,
   by the page's clock against the sim's time reference), while the realtime graph holds its
   2 % band and the dashboard uses <= 10 % of a core; no dashboard thread at realtime priority;
2. the fault panel: inject a 0.2 rad sensor bias by clicking (``/heli/fault_state`` changes,
   the page lists it, the measured angle moves off the true one; a screenshot is written);
   bad magnitudes are refused by the server's parser with nothing sent; a fault the injector
   refuses shows the injector's message; clear removes it;
3. foreign origins: a page of another origin in the same browser can neither inject (a
   "simple" cross-site POST included) nor open the stream; raw requests with a foreign Origin
   or Host are refused;
4. a closed page and the dashboard killed with -9 leave the loop alone; a node killed with -9
   shows as missing on the page.
"""

from __future__ import annotations

import http.client
import json
import os
import shutil
import signal
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest
from dash_util import BAND
from graphwatch import StealWindow, wait_until

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[2]
SCREENSHOT = ROOT / 'runs' / 'dashboard' / 'dashboard_fault.png'
MEASURE_S = 10.0


def _cpu_s(pid: int) -> float:
    text = Path(f'/proc/{pid}/stat').read_text()
    fields = text[text.rindex(')') + 2 :].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _policies(pid: int) -> dict[str, int]:
    out = {}
    for task in Path(f'/proc/{pid}/task').iterdir():
        try:
            text = (task / 'stat').read_text()
            comm = (task / 'comm').read_text().strip()
        except OSError:
            continue
        out[f'{comm}/{task.name}'] = int(text[text.rindex(')') + 2 :].split()[38])
    return out


def _open(chromium, url: str):
    page = chromium.new_page()
    errors: list[str] = []
    page.on('pageerror', lambda e: errors.append(str(e)))
    page.goto(url)
    _until(page, 'window.heliDash && heliDash.hello && heliDash.last.a', 20)
    page.errors = errors
    return page


def _page(page, expr: str):
    return page.evaluate(expr)


def _until(page, expr: str, timeout: float) -> None:
    """Wait until ``expr`` is true in the page (polled from here: Playwright's own
    wait_for_function evaluates strings inside the page, which the page's CSP forbids)."""
    assert wait_until(
        lambda: bool(
            page.evaluate(
                f'(() => {{ try {{ return !!({expr}); }} catch (e) {{ return false; }} }})()'
            )
        ),
        timeout,
    ), f'not true within {timeout} s: {expr}'


@pytest.fixture(scope='module')
def settled(dash_graph):
    """The graph in its band before the dashboard joins."""
    probe = dash_graph.probe

    def in_band() -> bool:
        now = time.monotonic()
        e = probe.worst(now - 0.5, now)
        return e[2] > 50 and e[0] <= BAND[0] and e[1] <= BAND[1]

    assert wait_until(in_band, 60.0), dash_graph.logs()
    dash_graph.start_dashboard()
    return dash_graph


@pytest.fixture(scope='module')
def page(settled, chromium):
    p = _open(chromium, settled.url)
    yield p
    if not p.is_closed():
        p.close()


def test_page_shows_the_loop_live_and_the_band_holds(settled, page):
    g = settled
    # pitch approaching (here: at) 1 rad, from the page's own data
    assert wait_until(lambda: abs(_page(page, 'heliDash.last.a[1]') - 1.0) < 0.05, 10.0)
    _page(page, 'heliDash.latencies.length = 0')
    pid = g.dash.pid
    t0, c0 = time.monotonic(), _cpu_s(pid)
    late0 = g.probe.late[-1][1] if g.probe.late else 0
    steal = StealWindow()
    draws0 = _page(page, 'heliDash.draws')
    rows0 = _page(page, 'heliDash.frames')
    time.sleep(MEASURE_S)  # the measurement window itself
    t1, c1 = time.monotonic(), _cpu_s(pid)
    cpu = (c1 - c0) / (t1 - t0)
    fps = (_page(page, 'heliDash.draws') - draws0) / (t1 - t0)
    frames = (_page(page, 'heliDash.frames') - rows0) / (t1 - t0)
    lat = sorted(_page(page, 'heliDash.latencies'))
    p95 = lat[int(0.95 * (len(lat) - 1))] if lat else float('inf')
    worst = g.probe.worst(t0, t1)
    late1 = g.probe.late[-1][1] if g.probe.late else 0
    pitch_page = _page(page, 'heliDash.last.a[1]')
    print(
        f'\ndashboard CPU {cpu:.1%} of a core; page {fps:.0f} draws/s, {frames:.0f} frames/s; '
        f'latency p50 {lat[len(lat) // 2] * 1e3:.1f} ms, p95 {p95 * 1e3:.1f} ms '
        f'(n={len(lat)}); worst |e| pitch {worst[0]:.4f} yaw {worst[1]:.4f} rad over '
        f'{worst[2]} samples; late answers +{late1 - late0}; page pitch {pitch_page:.4f}; '
        f'load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores'
    )
    assert g.probe.flowed(worst, MEASURE_S), f'ground truth did not flow: {worst}'
    assert worst[0] <= BAND[0] and worst[1] <= BAND[1], worst
    if steal.calm():
        assert late1 - late0 < 0.05 * 200 * MEASURE_S
    assert abs(pitch_page - 1.0) <= BAND[0] + 0.005
    # the server sends 20-60 frames/s (page.rate): that is the dashboard's; how many of them
    # headless Chromium draws is the browser's CPU (22-26/s here, 14/s at load 6.5): a live
    # chart, not a frame rate, is what the test holds the page to
    assert 20.0 <= frames <= 61.0, f'{frames} frames/s: the server decimates to page.rate'
    assert fps >= 5.0, f'{fps:.1f} draws/s: the chart is not live (load {os.getloadavg()[0]:.1f})'
    assert len(lat) > 10 * MEASURE_S and p95 < 0.100, (p95, len(lat), os.getloadavg())
    assert cpu <= 0.10, f'dashboard {cpu:.1%} of a core'
    fifo = {k: v for k, v in _policies(pid).items() if v != 0}
    assert not fifo, f'dashboard threads not at normal scheduling: {fifo}'
    assert not page.errors, page.errors


def _fault_count(g) -> int:
    return len(g.probe.fault_states)


def _result(page) -> dict:
    _until(page, 'heliDash.lastResult !== null', 10)
    return _page(page, 'heliDash.lastResult')


def _submit(page, target: str, model: str, pitch: str, yaw: str) -> dict:
    _page(page, 'heliDash.lastResult = null')
    page.select_option('#target', target)
    page.select_option('#model', model)
    page.fill('#mag-pitch', pitch)
    page.fill('#mag-yaw', yaw)
    page.click('#inject')
    return _result(page)


def test_fault_panel_injects_refuses_and_clears(settled, page):
    g = settled
    res = _submit(page, 'sensor', 'additive', '0.2', '0.2')
    assert res['ok'] and res['sent'], res
    assert wait_until(
        lambda: g.probe.faults() == [(res['id'], 'sensor', 'additive', (0.2, 0.2))], 5
    )
    row = page.locator(f'#faults tr[data-id="{res["id"]}"]')
    row.wait_for(timeout=5000)
    assert 'sensor' in row.inner_text() and 'additive' in row.inner_text()
    # the charts show it within a second: measured = true + 0.2 on the page's own data
    assert wait_until(
        lambda: abs(_page(page, 'heliDash.last.a[3] - heliDash.last.a[1]') - 0.2) < 0.01, 1.0
    )
    # let the chart show the fault's effect for a few seconds, then the screenshot
    t = _page(page, 'heliDash.last.a[0]')
    assert wait_until(lambda: _page(page, 'heliDash.last.a[0]') > t + 4.0, 10.0)
    SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SCREENSHOT), full_page=True)
    assert SCREENSHOT.stat().st_size > 20_000
    print(f'\nscreenshot: {SCREENSHOT}')

    # refused by the server's parser (heli_fault's): nothing sent, nothing changes
    for pitch, words in (
        ('1.5', 'must lie in [0, 1]'),
        ('nan', 'finite'),
        ('abc', 'not a number'),
    ):
        before = _fault_count(g)
        res = _submit(page, 'sensor', 'additive', pitch, '0')
        assert not res['ok'] and not res['sent'] and words in res['message'], res
        shown = page.inner_text('#fault-result')
        assert 'refused' in shown and words in shown, shown
        assert not wait_until(lambda: _fault_count(g) != before, 0.5), 'the fault state changed'
    # refused by the injector itself (the bound needs the sim's damping): its message shown
    res = _submit(page, 'component', 'additive', '-5', '0')
    assert not res['ok'] and res['sent'] and 'B_nom' in res['message'], res
    assert 'heli_fault_injector' in page.inner_text('#fault-result')
    assert len(g.probe.faults()) == 1

    # clear removes it
    _page(page, 'heliDash.lastResult = null')
    page.click('#clear-all')
    assert _result(page)['ok']
    assert wait_until(lambda: g.probe.faults() == [], 5)
    page.locator('#faults tr.none').wait_for(timeout=5000)
    assert wait_until(
        lambda: abs(_page(page, 'heliDash.last.a[3] - heliDash.last.a[1]')) < 0.01, 2
    )
    assert not page.errors, page.errors


class _Foreign(BaseHTTPRequestHandler):
    """A page of another origin (another port) that tries the dashboard from the browser."""

    target = ''

    def do_GET(self) -> None:
        body = FOREIGN_PAGE.replace('TARGET', self.target).encode()
        self.send_response(200)
        self.send_header('Content-Type', 'text/html')
        self.send_header('Content-Length', str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args) -> None:
        pass


FOREIGN_PAGE = """<!doctype html><html><body><script>
window.results = {};
const fault = JSON.stringify({target: 'sensor', model: 'additive', magnitude: [0.2, 0.2]});
fetch('TARGET/api/inject', {method: 'POST', headers: {'Content-Type': 'application/json'},
    body: fault}).then(r => r.status, e => 'blocked: ' + e).then(v => results.json = String(v));
fetch('TARGET/api/inject', {method: 'POST', mode: 'no-cors', headers: {'Content-Type':
    'text/plain'}, body: fault}).then(r => 'opaque', e => 'blocked').then(v => results.simple = v);
const ws = new WebSocket('TARGET'.replace('http', 'ws') + '/ws');
ws.onmessage = () => { results.ws = 'got data'; };
ws.onerror = () => { results.ws = results.ws || 'error'; };
ws.onclose = () => { results.ws = results.ws || 'closed'; };
</script></body></html>"""


def _raw(url: str, method: str, path: str, headers: dict, body: bytes | None = None):
    host, port = url.split('//')[1].rstrip('/').split(':')
    conn = http.client.HTTPConnection(host, int(port), timeout=5)
    conn.request(method, path, body=body, headers=headers)
    r = conn.getresponse()
    out = (r.status, r.read().decode(errors='replace'))
    conn.close()
    return out


def test_foreign_origins_are_refused(settled, chromium):
    g = settled
    hostport = g.url.split('//')[1].rstrip('/')
    fault = json.dumps({'target': 'sensor', 'model': 'additive', 'magnitude': [0.2, 0.2]})
    before = _fault_count(g)
    js = {'Content-Type': 'application/json', 'Host': hostport}
    assert (
        _raw(g.url, 'POST', '/api/inject', {**js, 'Origin': 'http://evil.example'}, fault)[0]
        == 403
    )
    assert _raw(g.url, 'POST', '/api/inject', js, fault.encode())[0] == 403  # no Origin
    own = {**js, 'Origin': f'http://{hostport}'}
    status, text = _raw(g.url, 'POST', '/api/inject', {**own, 'Content-Type': 'text/plain'}, b'x')
    assert status == 403 and 'application/json' in text
    status, text = _raw(g.url, 'GET', '/', {'Host': f'evil.example:{hostport.split(":")[1]}'})
    assert status == 403 and 'Host' in text  # DNS rebinding
    upgrade = {
        'Host': hostport,
        'Upgrade': 'websocket',
        'Connection': 'Upgrade',
        'Sec-WebSocket-Key': 'dGhlIHNhbXBsZSBub25jZQ==',
        'Sec-WebSocket-Version': '13',
    }
    assert _raw(g.url, 'GET', '/ws', {**upgrade, 'Origin': 'http://evil.example'})[0] == 403
    # the same request from the page's own origin is let in (the check refuses only strangers)
    conn = http.client.HTTPConnection(*hostport.split(':'), timeout=5)
    conn.request('GET', '/ws', headers={**upgrade, 'Origin': f'http://{hostport}'})
    assert conn.getresponse().status == 101
    conn.close()

    # a page of another origin in the same browser
    _Foreign.target = g.url.rstrip('/')
    srv = ThreadingHTTPServer(('127.0.0.1', 0), _Foreign)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    try:
        evil = chromium.new_page()
        evil.goto(f'http://127.0.0.1:{srv.server_address[1]}/')
        _until(
            evil,
            'results.json !== undefined && results.simple !== undefined && '
            'results.ws !== undefined',
            10,
        )
        results = evil.evaluate('results')
        evil.close()
    finally:
        srv.shutdown()
    print(f'\nforeign page: {results}')
    assert results['ws'] != 'got data' and results['json'].startswith('blocked'), results
    assert not wait_until(lambda: _fault_count(g) != before, 1.0), 'a foreign page changed faults'
    assert g.probe.faults() == []
    log = g.dash.output()
    assert 'refused' in log and 'Origin' in log


def test_killed_dashboard_leaves_the_loop_alone_and_a_killed_node_shows_missing(
    settled, page, chromium
):
    g = settled
    page.close()  # a browser that goes away
    g.dash.send_signal(signal.SIGKILL)
    assert wait_until(lambda: not g.dash.alive(), 5)
    t0 = time.monotonic()
    late0 = g.probe.late[-1][1] if g.probe.late else 0
    steal = StealWindow()
    time.sleep(5.0)  # the window over which the loop must hold
    worst = g.probe.worst(t0, time.monotonic())
    late1 = g.probe.late[-1][1] if g.probe.late else 0
    print(f'\nafter kill -9 of the dashboard: worst |e| {worst}, late answers +{late1 - late0}')
    assert all(p.alive() for p in g.procs.values())
    assert g.probe.flowed(worst, 5.0), f'ground truth did not flow: {worst}'
    assert worst[0] <= BAND[0] and worst[1] <= BAND[1], worst
    if steal.calm():
        assert late1 - late0 < 0.05 * 200 * 5

    g.start_dashboard()
    p = _open(chromium, g.url)
    live = "['sim','injector','controller'].every(k => heliDash.state.nodes[k].state === 'live')"
    _until(p, f'heliDash.state && {live}', 15)
    killed = time.time()
    g.procs['heli_smc_controller'].kill()
    _until(p, "heliDash.state.nodes.controller.state === 'missing'", 5)
    noticed = time.time()
    st = _page(p, 'heliDash.state.nodes')
    li = p.locator('#nodes li[data-label="controller"]')
    assert li.get_attribute('data-state') == 'missing' and 'missing since' in li.inner_text()
    assert killed - 1.0 <= st['controller']['since'] <= noticed
    banner = p.inner_text('#banner')
    assert 'heli_smc_controller missing since' in banner, banner
    _until(p, 'heliDash.stale.sliding !== undefined', 5)
    assert st['sim']['state'] == 'live' and st['injector']['state'] == 'live', st
    print(f'controller shown missing {noticed - killed:.2f} s after kill -9: {banner!r}')
    assert not p.errors, p.errors
    p.close()
    # Ctrl-C ends the dashboard and the nodes it watched cleanly, whatever they saw
    assert g.dash.stop() == 0, g.dash.output()[-2000:]
    for name in ('heli_fault_injector', 'heli_sim_node'):
        assert g.procs[name].stop() == 0, g.procs[name].output()[-2000:]


def test_screenshot_copy_is_committed():
    """docs/ keeps a copy of the screenshot this module writes (the README shows it)."""
    doc = ROOT / 'docs' / 'dashboard.png'
    if SCREENSHOT.is_file() and os.environ.get('HELI_UPDATE_SCREENSHOT'):
        shutil.copyfile(SCREENSHOT, doc)
    assert doc.is_file() and doc.stat().st_size > 20_000
