// heli-ftc dashboard page: live charts (uPlot), the rig (SVG), node status, loop health, FDI and
// the fault panel. Data comes over one WebSocket from heli_dashboard (already decimated there);
// fault requests go to the server's /api/inject and /api/clear, which check them and call the
// injector's own services. window.heliDash holds what the page shows, for people and tests.
'use strict';

(function () {
  const D = (window.heliDash = {
    connected: false,
    disconnectedAt: null,
    hello: null,
    state: null,
    frames: 0,
    last: {},          // newest rows: a = [t, θ, ψ, θm, ψm, θr, ψr], v = [t, Vp, Vy, Vcp, Vcy], s = [t, sp, sy]
    lastAt: {},        // performance.now() when each row kind last arrived
    latencies: [],     // s from a sample's publication (sim's time reference) to its arrival here
    delivery: [],      // s from the server's send of that frame to its arrival here
    fps: 0,
    draws: 0,
    lastResult: null,  // answer to the latest inject or clear
    stale: {},         // chart id -> reason shown, or absent
  });
  const $ = (id) => document.getElementById(id);
  const buf = { a: [[], [], [], [], [], [], []], v: [[], [], [], [], []], s: [[], [], []] };
  let tRef = null; // plant time t (s) at performance.now() = perf (ms)
  let charts = null;

  const win = () => (D.hello ? D.hello.window : 20);
  const nowPlant = () => (tRef ? tRef.t + (performance.now() - tRef.perf) / 1000 : null);
  const hms = (wall) => new Date(wall * 1000).toLocaleTimeString([], { hour12: false });
  const fmt = (x, digits = 3) => (x === null || x === undefined ? '–' : Number(x).toFixed(digits));

  function push(key, row) {
    const b = buf[key];
    const n = b[0].length;
    if (n && row[0] < b[0][n - 1] - 0.5) {
      for (const col of b) col.length = 0; // plant time went back: a new run (or a bag looped)
    } else if (n && row[0] <= b[0][n - 1]) {
      return;
    }
    for (let i = 0; i < b.length; i++) b[i].push(row[i] === undefined ? null : row[i]);
    D.last[key] = row;
    D.lastAt[key] = performance.now();
  }

  function trim(key, tmin) {
    const b = buf[key];
    let k = 0;
    while (k < b[0].length && b[0][k] < tmin) k++;
    if (k > 0) for (const col of b) col.splice(0, k);
  }

  // -- charts ---------------------------------------------------------------------------------
  function series(label, stroke, dash) {
    return { label, stroke, width: 1.5, dash, points: { show: false } };
  }

  function chart(id, lines, height) {
    const el = $(id);
    const opts = {
      width: Math.max(300, el.clientWidth - 16),
      height,
      scales: { x: { time: false } },
      cursor: { show: false },
      legend: { show: true, live: false },
      axes: [{ label: 'plant time (s)', labelSize: 18, size: 30 }, { size: 52 }],
      series: [{ label: 't' }, ...lines],
    };
    return new uPlot(opts, [[], ...lines.map(() => [])], el);
  }

  function makeCharts() {
    charts = {
      pitch: chart('chart-pitch', [
        series('true', '#1d2330'),
        series('measured', '#e07b00', [4, 3]),
        series('reference', '#2e7d32'),
      ], 170),
      yaw: chart('chart-yaw', [
        series('true', '#1d2330'),
        series('measured', '#e07b00', [4, 3]),
        series('reference', '#2e7d32'),
      ], 170),
      volts: chart('chart-volts', [
        series('V_p applied', '#d9452f'),
        series('V_y applied', '#2f6fd9'),
        series('V_p cmd', '#f29a8c', [3, 3]),
        series('V_y cmd', '#8fb1ef', [3, 3]),
        series('+V_p max', '#d9452f', [8, 6]),
        series('−V_p max', '#d9452f', [8, 6]),
        series('+V_y max', '#2f6fd9', [8, 6]),
        series('−V_y max', '#2f6fd9', [8, 6]),
      ], 170),
      sliding: chart('chart-sliding', [series('s_pitch', '#d9452f'), series('s_yaw', '#2f6fd9')], 150),
    };
    window.addEventListener('resize', () => {
      for (const [key, u] of Object.entries(charts)) {
        u.setSize({ width: Math.max(300, $('chart-' + key).clientWidth - 16), height: u.height });
      }
    });
  }

  const limits = [[], [], [], []];
  function limitArrays(n) {
    const vm = D.hello.v_max;
    const vals = [vm[0], -vm[0], vm[1], -vm[1]];
    for (let i = 0; i < 4; i++) {
      const arr = limits[i];
      if (arr.length !== n || arr[0] !== vals[i]) {
        arr.length = n;
        arr.fill(vals[i]);
      }
    }
    return limits;
  }

  function setStale(key, reason) {
    const el = $('chart-' + key);
    const note = el.querySelector('.stale-note');
    if (reason) {
      el.classList.add('stale');
      note.hidden = false;
      note.textContent = reason;
      D.stale[key] = reason;
    } else {
      el.classList.remove('stale');
      note.hidden = true;
      delete D.stale[key];
    }
  }

  // a chart is stale when the node that feeds it is missing, when its rows stopped coming (by
  // this page's own clock), or when the dashboard itself is gone
  function staleness() {
    const nodes = (D.state && D.state.nodes) || {};
    const limit = 1000 * Math.max(1.0, 3 * (D.hello ? D.hello.stale_after : 0.5));
    const feeds = { pitch: ['a', 'sim'], yaw: ['a', 'sim'], volts: ['v', 'injector'], sliding: ['s', 'controller'] };
    for (const [key, [kind, label]] of Object.entries(feeds)) {
      let reason = null;
      const st = nodes[label];
      if (!D.connected) {
        reason = 'dashboard connection lost' + (D.disconnectedAt ? ' since ' + hms(D.disconnectedAt) : '');
      } else if (st && st.state !== 'live') {
        reason = `${st.node} missing since ${hms(st.since)}`;
      } else if (!D.lastAt[kind] || performance.now() - D.lastAt[kind] > limit) {
        reason = D.lastAt[kind] ? 'no data for ' + ((performance.now() - D.lastAt[kind]) / 1000).toFixed(1) + ' s' : 'no data yet';
      }
      setStale(key, reason);
    }
    $('side').classList.toggle('stale', !!D.stale.pitch);
    $('top').classList.toggle('stale', !!D.stale.yaw);
  }

  let fpsCount = 0;
  let fpsSince = performance.now();
  let lastDraw = 0;
  function draw() {
    if (!charts) return;
    const now = nowPlant();
    if (now === null) {
      staleness(); // nothing has come yet: say so over the empty charts
      return;
    }
    const started = performance.now();
    const tmin = now - win();
    for (const k of Object.keys(buf)) trim(k, tmin - 1);
    const a = buf.a;
    const v = buf.v;
    const s = buf.s;
    const x = { min: tmin, max: now };
    const upd = (u, data) => u.batch(() => {
      u.setData(data, true);
      u.setScale('x', x);
    });
    upd(charts.pitch, [a[0], a[1], a[3], a[5]]);
    upd(charts.yaw, [a[0], a[2], a[4], a[6]]);
    upd(charts.volts, [v[0], v[1], v[2], v[3], v[4], ...limitArrays(v[0].length)]);
    upd(charts.sliding, [s[0], s[1], s[2]]);
    drawRig();
    staleness();
    D.draws++;
    fpsCount++;
    const t = performance.now();
    D.drawMs = 0.9 * (D.drawMs || 0) + 0.1 * (t - started); // what a frame costs this page
    if (t - fpsSince >= 1000) {
      D.fps = (1000 * fpsCount) / (t - fpsSince);
      fpsCount = 0;
      fpsSince = t;
      showHealth();
    }
    $('clock').textContent = 'plant t = ' + now.toFixed(1) + ' s';
  }

  function loop(ts) {
    requestAnimationFrame(loop);
    if (ts - lastDraw < 30) return; // every other display frame: about 30 per second
    lastDraw = ts;
    draw();
  }

  // -- the rig ----------------------------------------------------------------------------------
  const deg = (r) => (r * 180) / Math.PI;
  function drawRig() {
    const r = D.last.a;
    if (!r) return;
    const [, th, ps, , , thr, psr] = r;
    if (th !== null) $('side-arm').setAttribute('transform', `rotate(${-deg(th)})`);
    if (ps !== null) $('top-arm').setAttribute('transform', `rotate(${-deg(ps)}) scale(${Math.max(0.2, Math.cos(th || 0))} 1)`);
    const sg = $('side-ghost');
    const tg = $('top-ghost');
    sg.style.display = thr === null ? 'none' : '';
    tg.style.display = psr === null ? 'none' : '';
    if (thr !== null) sg.setAttribute('transform', `rotate(${-deg(thr)})`);
    if (psr !== null) tg.setAttribute('transform', `rotate(${-deg(psr)}) scale(${Math.max(0.2, Math.cos(thr || 0))} 1)`);
    $('pitch-val').textContent = `${fmt(th)} rad (ref ${fmt(thr)})`;
    $('yaw-val').textContent = `${fmt(ps)} rad (ref ${fmt(psr)})`;
  }

  // -- state: nodes, health, faults, FDI --------------------------------------------------------
  function showNodes() {
    const nodes = (D.state && D.state.nodes) || {};
    const ul = $('nodes');
    ul.textContent = '';
    const missing = [];
    const wall = Date.now() / 1000;
    for (const [label, st] of Object.entries(nodes)) {
      const li = document.createElement('li');
      li.className = st.state === 'live' ? 'live' : 'missing';
      li.dataset.label = label;
      li.dataset.state = st.state;
      li.dataset.since = st.since;
      li.title = st.why;
      li.textContent = st.state === 'live' ? `${label} ✓` : `${label} missing since ${hms(st.since)}`;
      ul.appendChild(li);
      if (st.state !== 'live') {
        missing.push(`${st.node} missing since ${hms(st.since)} (${Math.max(0, wall - st.since).toFixed(0)} s): ${st.why}`);
      }
    }
    if (!D.connected) missing.unshift('heli_dashboard not reachable' + (D.disconnectedAt ? ' since ' + hms(D.disconnectedAt) : '') + ': the page retries every 2 s');
    const banner = $('banner');
    banner.hidden = missing.length === 0;
    banner.textContent = '';
    for (const line of missing) {
      const div = document.createElement('div');
      div.textContent = line;
      banner.appendChild(div);
    }
  }

  function p95(values) {
    if (!values.length) return null;
    const s = [...values].sort((x, y) => x - y);
    return s[Math.min(s.length - 1, Math.floor(0.95 * s.length))];
  }

  function dl(el, rows) {
    el.textContent = '';
    for (const [k, v] of rows) {
      const dt = document.createElement('dt');
      dt.textContent = k;
      const dd = document.createElement('dd');
      dd.textContent = v;
      dd.dataset.key = k;
      el.append(dt, dd);
    }
  }

  function showHealth() {
    const h = (D.state && D.state.health) || {};
    const lat = p95(D.latencies.slice(-300));
    dl($('health'), [
      ['missed periods (sim)', h.missed_periods ?? '–'],
      ['late answers (sim)', h.late_answers ?? '–'],
      ['tick gap (sim, longest in 1 s)', h.tick_gap_ms == null ? '–' : fmt(h.tick_gap_ms, 1) + ' ms'],
      ['measurement age (controller)', h.measurement_age_ms == null ? '–' : fmt(h.measurement_age_ms, 2) + ' ms'],
      ['control law', h.law ?? '–'],
      ['page latency p95', lat == null ? '–' : fmt(lat * 1000, 1) + ' ms'],
      ['page frames per second', fmt(D.fps, 0)],
      ['dashboard CPU', h.dashboard_cpu == null ? '–' : (100 * h.dashboard_cpu).toFixed(1) + ' % of a core'],
      ['pages open', h.pages ?? '–'],
    ]);
    const f = D.state && D.state.fdi;
    $('fdi-panel').hidden = !f;
    if (f) {
      const pair = (p) => `[${fmt(p[0])}, ${fmt(p[1])}]`;
      dl($('fdi'), [
        ['stream', f.fresh ? 'live' : 'stopped'],
        ['mode', f.mode || '(heli_fdi_node)'],
        ['alarm', f.alarm ? 'yes' : 'no'],
        ['detected', f.detected ? 'yes' : 'no'],
        ['isolated', f.isolated ? `${f.location} ${f.model}` : 'no'],
        ['axes', `pitch ${f.axes[0] ? '✗' : '–'}, yaw ${f.axes[1] ? '✗' : '–'}`],
        ['compensating', f.compensating ? 'yes' : 'no'],
        ['bias (rad)', pair(f.bias)],
        ['sensor additive b (rad)', pair(f.sensor_additive)],
        ['actuator loss l', pair(f.loss)],
        ['damping change (N·m·s/rad)', pair(f.damping_delta)],
      ]);
    }
  }

  function showFaults() {
    const faults = (D.state && D.state.faults) || [];
    const tb = $('faults');
    tb.textContent = '';
    if (!faults.length) {
      const tr = document.createElement('tr');
      tr.className = 'none';
      const td = document.createElement('td');
      td.colSpan = 8;
      td.textContent = 'no faults';
      tr.appendChild(td);
      tb.appendChild(tr);
      return;
    }
    for (const f of faults) {
      const tr = document.createElement('tr');
      tr.dataset.id = f.id;
      tr.className = f.active ? 'active' : 'pending';
      const cells = [f.id, f.active ? 'active' : 'pending', f.target, f.model,
        `[${f.magnitude.map((m) => fmt(m, 3)).join(', ')}]`, `${fmt(f.start, 2)} s`,
        f.duration ? `${fmt(f.duration, 2)} s` : 'permanent'];
      for (const c of cells) {
        const td = document.createElement('td');
        td.textContent = c;
        tr.appendChild(td);
      }
      const td = document.createElement('td');
      const b = document.createElement('button');
      b.type = 'button';
      b.textContent = 'clear';
      b.className = 'clear-one';
      b.addEventListener('click', () => request('/api/clear', { ids: [f.id] }));
      td.appendChild(b);
      tr.appendChild(td);
      tb.appendChild(tr);
    }
  }

  // -- fault panel -----------------------------------------------------------------------------
  function fillModels() {
    const t = $('target').value;
    const sel = $('model');
    const prev = sel.value;
    sel.textContent = '';
    for (const m of D.hello.models[t] || []) sel.add(new Option(m, m));
    if ([...sel.options].some((o) => o.value === prev)) sel.value = prev;
    showDoc();
  }
  function showDoc() {
    $('mag-doc').textContent = 'magnitude per axis: ' + (D.hello.magnitude_doc[`${$('target').value} ${$('model').value}`] || '');
  }
  function setupForm() {
    const t = $('target');
    t.textContent = '';
    for (const x of D.hello.targets) t.add(new Option(x, x));
    t.addEventListener('change', fillModels);
    $('model').addEventListener('change', showDoc);
    fillModels();
    $('fault-form').addEventListener('submit', (ev) => {
      ev.preventDefault();
      // sent as typed: the server parses and checks every field (heli_fault's parser)
      request('/api/inject', {
        target: $('target').value,
        model: $('model').value,
        magnitude: [$('mag-pitch').value, $('mag-yaw').value],
        start: $('start').value,
        duration: $('duration').value,
        seed: $('seed').value,
      });
    });
    $('clear-all').addEventListener('click', () => request('/api/clear', { ids: [] }));
  }

  async function request(path, body) {
    const out = $('fault-result');
    let res;
    try {
      const r = await fetch(path, {
        method: 'POST',
        headers: { 'Content-Type': 'application/json' },
        body: JSON.stringify(body),
      });
      const text = await r.text();
      try {
        res = JSON.parse(text);
      } catch (e) {
        res = { ok: false, sent: false, message: `HTTP ${r.status}: ${text.trim()}` };
      }
    } catch (e) {
      res = { ok: false, sent: false, message: 'heli_dashboard not reachable: ' + e };
    }
    res.path = path;
    D.lastResult = res;
    out.hidden = false;
    out.className = 'result ' + (res.ok ? 'ok' : 'refused');
    const who = res.sent ? 'heli_fault_injector' : 'heli_dashboard (nothing sent)';
    out.textContent = res.ok ? res.message : `refused by ${who}: ${res.message}`;
  }

  // -- the stream --------------------------------------------------------------------------------
  function onMessage(m) {
    if (m.k === 'frame') {
      D.frames++;
      if (m.t !== null && m.t !== undefined) tRef = { t: m.t, perf: performance.now() - 1000 * (Date.now() / 1000 - m.at) };
      if (m.a) {
        push('a', m.a);
        if (m.off !== undefined) {
          D.latencies.push(m.at - (m.a[0] + m.off)); // arrival (stream worker) - publication
          D.delivery.push(m.at - m.w); // of that: from the server's send to here
          if (D.latencies.length > 3000) {
            D.latencies.splice(0, 1000);
            D.delivery.splice(0, 1000);
          }
        }
      }
      if (m.v) push('v', m.v);
      if (m.s) push('s', m.s);
      if (m.law) $('law').textContent = 'law ' + m.law;
    } else if (m.k === 'state') {
      D.state = m;
      showNodes();
      showFaults();
    } else if (m.k === 'hello') {
      const first = !D.hello;
      D.hello = m;
      $('domain').textContent = 'ROS domain ' + m.domain;
      if (first) {
        makeCharts();
        setupForm();
        requestAnimationFrame(loop);
      }
    }
  }

  function opened() {
    D.connected = true;
    D.disconnectedAt = null;
    $('conn').className = 'badge live';
    $('conn').textContent = 'connected';
  }

  function closed() {
    if (D.connected || D.disconnectedAt === null) D.disconnectedAt = Date.now() / 1000;
    D.connected = false;
    $('conn').className = 'badge missing';
    $('conn').textContent = 'disconnected since ' + hms(D.disconnectedAt);
    showNodes();
  }

  // the WebSocket lives in a worker (stream.js), off this render thread; it reconnects itself
  function connect() {
    const worker = new Worker('/static/stream.js');
    worker.onmessage = (ev) => {
      const m = ev.data;
      if (m.k === 'open') opened();
      else if (m.k === 'close') closed();
      else onMessage(m);
    };
    worker.postMessage({ url: `ws://${location.host}/ws` });
  }

  connect();
})();
