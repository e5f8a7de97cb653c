// The dashboard's page: one WebSocket (/ws) brings a snapshot of the run, then updates at
// the display rate. Everything is drawn on 2D canvases by this file (no libraries), so it
// runs in any browser, offline, and in headless Chromium without a GPU.
'use strict';

const S = {
  meta: {}, points: [], events: [], latest: null, link: null, done: false,
  connected: false, messages: 0, follow: true, cursor: 0,
  latency: [],             // [wall_s, latency_us] per update (live)
  cams: { traj: { az: -0.7, el: 0.45 }, rocket: { az: -0.9, el: 0.25 } },
  dirty: true,
};
// For tests and for the curious: the page's state and what it last drew.
window.dashboard = S;

const $ = (id) => document.getElementById(id);
const COLORS = ['#c81e1e', '#1e46c8', '#14963c', '#c88200', '#8228aa', '#505050'];
const FIN_COLORS = ['#d23c3c', '#2e9a48', '#2f5fd0', '#e08a00'];

// ---------------------------------------------------------------- the stream
function connect() {
  const ws = new WebSocket((location.protocol === 'https:' ? 'wss://' : 'ws://') + location.host + '/ws');
  ws.onopen = () => { S.connected = true; S.dirty = true; };
  ws.onmessage = (ev) => { handle(JSON.parse(ev.data)); };
  ws.onclose = () => {
    S.connected = false; S.dirty = true;
    if (!S.done) setTimeout(connect, 1000);
  };
}

function handle(m) {
  S.messages++;
  if (m.type === 'snapshot') {
    S.meta = m.meta || {};
    S.points = m.points || [];
    S.events = m.events || [];
  } else if (m.type === 'update') {
    // Points carry their index: drop the ones we already have (a snapshot may overlap).
    const skip = S.points.length - m.first;
    if (skip < 0) return; // a gap cannot happen (a lagging client gets a snapshot)
    for (let i = skip; i < m.points.length; i++) S.points.push(m.points[i]);
    for (const e of m.events) S.events.push(e);
  }
  S.latest = m.latest || S.latest;
  S.link = m.link || S.link;
  S.done = !!m.done;
  if (S.link && S.link.latency_us != null) S.latency.push([S.link.wall_s, S.link.latency_us]);
  S.dirty = true;
}

// ---------------------------------------------------------------- helpers
function fmt(x, d) {
  if (x === null || x === undefined || Number.isNaN(x)) return '–';
  const a = Math.abs(x);
  if (d === undefined) d = a >= 1000 ? 0 : a >= 100 ? 1 : a >= 1 ? 2 : 4;
  return x.toFixed(d);
}
function setText(id, s) { const e = $(id); if (e && e.textContent !== s) e.textContent = s; }

function sizeCanvas(c) {
  const dpr = window.devicePixelRatio || 1;
  const w = Math.max(50, Math.round(c.clientWidth * dpr));
  const h = Math.max(50, Math.round(c.clientHeight * dpr));
  if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
  const g = c.getContext('2d');
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  return [g, c.clientWidth, c.clientHeight];
}

function niceTicks(lo, hi, n) {
  const span = hi - lo;
  if (!(span > 0)) return [lo];
  const step0 = span / n;
  const mag = Math.pow(10, Math.floor(Math.log10(step0)));
  const step = [1, 2, 5, 10].map((k) => k * mag).find((s) => s >= step0) || 10 * mag;
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  return out;
}
function tickLabel(v) {
  const a = Math.abs(v);
  if (a !== 0 && (a >= 1e5 || a < 1e-3)) return v.toExponential(1);
  return String(Math.round(v * 1e6) / 1e6);
}

// A line plot. series: [{label, color, x: [], y: [], dots}]. Writes the number of points
// drawn into the canvas' data-n (the test reads it).
function plot(c, title, xlabel, series, opts) {
  opts = opts || {};
  const [g, W, H] = sizeCanvas(c);
  g.clearRect(0, 0, W, H);
  g.fillStyle = '#fff'; g.fillRect(0, 0, W, H);
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity, n = 0;
  for (const s of series) {
    for (let i = 0; i < s.x.length; i++) {
      const x = s.x[i], y = s.y[i];
      if (x === null || y === null || !isFinite(x) || !isFinite(y)) continue;
      if (x < x0) x0 = x; if (x > x1) x1 = x; if (y < y0) y0 = y; if (y > y1) y1 = y; n++;
    }
  }
  const L = 58, R = 8, T = 18, B = 30;
  g.fillStyle = '#1c2330'; g.font = '600 11px sans-serif'; g.textAlign = 'left';
  g.fillText(title, L, 12);
  c.dataset.n = String(n);
  if (n === 0) {
    g.fillStyle = '#889'; g.font = '11px sans-serif';
    g.fillText('no data yet', L + 10, T + 30);
    return;
  }
  if (x1 - x0 < 1e-9) { x1 = x0 + 1; }
  if (y1 - y0 < 1e-12) { const m = Math.max(Math.abs(y0) * 0.05, 1e-6); y0 -= m; y1 += m; }
  else { const m = (y1 - y0) * 0.06; y0 -= m; y1 += m; }
  const px = (x) => L + (x - x0) / (x1 - x0) * (W - L - R);
  const py = (y) => H - B - (y - y0) / (y1 - y0) * (H - T - B);
  g.strokeStyle = '#e3e6ea'; g.lineWidth = 1; g.fillStyle = '#556'; g.font = '10px sans-serif';
  g.textAlign = 'right';
  for (const v of niceTicks(y0, y1, 4)) {
    const y = py(v); g.beginPath(); g.moveTo(L, y); g.lineTo(W - R, y); g.stroke();
    g.fillText(tickLabel(v), L - 4, y + 3);
  }
  g.textAlign = 'center';
  for (const v of niceTicks(x0, x1, 6)) {
    const x = px(v); g.beginPath(); g.moveTo(x, T); g.lineTo(x, H - B); g.stroke();
    g.fillText(tickLabel(v), x, H - B + 12);
  }
  g.fillText(xlabel, L + (W - L - R) / 2, H - 4);
  g.strokeStyle = '#889'; g.strokeRect(L, T, W - L - R, H - T - B);
  if (opts.markers) {
    g.strokeStyle = '#0004'; g.setLineDash([3, 3]);
    for (const e of opts.markers) {
      if (e.t < x0 || e.t > x1) continue;
      const x = px(e.t); g.beginPath(); g.moveTo(x, T); g.lineTo(x, H - B); g.stroke();
    }
    g.setLineDash([]);
  }
  g.save(); g.beginPath(); g.rect(L, T, W - L - R, H - T - B); g.clip();
  for (const s of series) {
    g.strokeStyle = s.color; g.fillStyle = s.color; g.lineWidth = 1.5;
    if (s.dots) {
      for (let i = 0; i < s.x.length; i++) {
        const y = s.y[i]; if (y === null || !isFinite(y)) continue;
        g.fillRect(px(s.x[i]) - 1, py(y) - 1, 2, 2);
      }
    } else {
      g.beginPath(); let pen = false;
      for (let i = 0; i < s.x.length; i++) {
        const y = s.y[i];
        if (y === null || !isFinite(y)) { pen = false; continue; }
        if (pen) g.lineTo(px(s.x[i]), py(y)); else { g.moveTo(px(s.x[i]), py(y)); pen = true; }
      }
      g.stroke();
    }
  }
  if (opts.cursor !== undefined && opts.cursor >= x0 && opts.cursor <= x1) {
    g.strokeStyle = '#000a'; g.beginPath(); g.moveTo(px(opts.cursor), T); g.lineTo(px(opts.cursor), H - B); g.stroke();
  }
  g.restore();
  // legend
  g.font = '10px sans-serif'; g.textAlign = 'left';
  let lx = L + 6;
  for (const s of series) {
    if (!s.label) continue;
    g.fillStyle = s.color; g.fillRect(lx, T + 5, 10, 3);
    g.fillStyle = '#333'; g.fillText(s.label, lx + 13, T + 10);
    lx += 18 + g.measureText(s.label).width;
  }
}

function histogram(c, title, edges, counts) {
  const [g, W, H] = sizeCanvas(c);
  g.fillStyle = '#fff'; g.fillRect(0, 0, W, H);
  g.fillStyle = '#1c2330'; g.font = '600 11px sans-serif'; g.textAlign = 'left';
  g.fillText(title, 8, 12);
  const total = counts ? counts.reduce((a, b) => a + b, 0) : 0;
  c.dataset.n = String(total);
  if (!counts || total === 0) {
    g.fillStyle = '#889'; g.font = '11px sans-serif';
    g.fillText(counts ? 'no ticks yet' : 'lockstep: no deadlines', 18, 40);
    return;
  }
  const L = 40, B = 30, T = 20, n = counts.length, bw = (W - L - 8) / n;
  // log scale so the rare late ticks show next to the many punctual ones
  const top = Math.log10(Math.max(...counts) + 1);
  g.font = '9px sans-serif'; g.textAlign = 'center';
  for (let i = 0; i < n; i++) {
    const h = Math.log10(counts[i] + 1) / top * (H - T - B);
    g.fillStyle = i >= 7 ? '#c0282d' : '#3157b0';
    g.fillRect(L + i * bw + 1, H - B - h, bw - 2, h);
    g.fillStyle = '#333';
    if (counts[i] > 0) g.fillText(String(counts[i]), L + (i + 0.5) * bw, H - B - h - 2);
    const lab = i < edges.length ? '<' + edges[i] : '≥' + edges[edges.length - 1];
    g.fillText(lab, L + (i + 0.5) * bw, H - B + 11);
  }
  g.fillText('tick lateness (µs), count on a log scale', L + (W - L) / 2, H - 4);
}

// ---------------------------------------------------------------- 3D (2D canvas projection)
// World: x east, y north, z up. The camera turns about z (az) and tilts (el).
function project(v, cam) {
  const ca = Math.cos(cam.az), sa = Math.sin(cam.az), ce = Math.cos(cam.el), se = Math.sin(cam.el);
  const x1 = ca * v[0] - sa * v[1], y1 = sa * v[0] + ca * v[1];
  return [x1, y1 * se + v[2] * ce, y1 * ce - v[2] * se]; // screen x, screen up, depth
}

function dragToTurn(c, cam) {
  let last = null;
  c.addEventListener('pointerdown', (e) => { last = [e.clientX, e.clientY]; c.setPointerCapture(e.pointerId); });
  c.addEventListener('pointermove', (e) => {
    if (!last) return;
    cam.az += (e.clientX - last[0]) * 0.01;
    cam.el = Math.max(-1.5, Math.min(1.5, cam.el + (e.clientY - last[1]) * 0.01));
    last = [e.clientX, e.clientY]; S.dirty = true;
  });
  c.addEventListener('pointerup', () => { last = null; });
}

function drawTrajectory(c, pts, cur) {
  const cam = S.cams.traj;
  const [g, W, H] = sizeCanvas(c);
  g.fillStyle = '#f8fafc'; g.fillRect(0, 0, W, H);
  const P = pts.map((p) => [p.neu[1], p.neu[0], p.neu[2]]);
  if (cur) P.push([cur.neu[1], cur.neu[0], cur.neu[2]]);
  let r = 5;
  for (const v of P) r = Math.max(r, Math.abs(v[0]), Math.abs(v[1]));
  let zmax = 5;
  for (const v of P) zmax = Math.max(zmax, v[2]);
  r = Math.max(r * 1.2, zmax * 0.25);
  // fit the box [-r, r]^2 x [0, zmax] into the canvas
  const corners = [];
  for (const x of [-r, r]) for (const y of [-r, r]) for (const z of [0, zmax]) corners.push(project([x, y, z], cam));
  const sx0 = Math.min(...corners.map((q) => q[0])), sx1 = Math.max(...corners.map((q) => q[0]));
  const sy0 = Math.min(...corners.map((q) => q[1])), sy1 = Math.max(...corners.map((q) => q[1]));
  const k = Math.min((W - 30) / (sx1 - sx0), (H - 30) / (sy1 - sy0));
  const to = (v) => { const q = project(v, cam); return [15 + (q[0] - sx0) * k + ((W - 30) - (sx1 - sx0) * k) / 2, H - 15 - (q[1] - sy0) * k - ((H - 30) - (sy1 - sy0) * k) / 2]; };
  const line = (a, b) => { const p = to(a), q = to(b); g.beginPath(); g.moveTo(p[0], p[1]); g.lineTo(q[0], q[1]); g.stroke(); };
  // ground grid
  g.strokeStyle = '#d5dbe3'; g.lineWidth = 1;
  for (const v of niceTicks(-r, r, 6)) { line([v, -r, 0], [v, r, 0]); line([-r, v, 0], [r, v, 0]); }
  g.strokeStyle = '#889'; line([-r, -r, 0], [-r, -r, zmax]);
  g.fillStyle = '#556'; g.font = '11px sans-serif'; g.textAlign = 'center';
  const lab = (v, s) => { const p = to(v); g.fillText(s, p[0], p[1]); };
  lab([r * 1.08, 0, 0], 'E'); lab([0, r * 1.08, 0], 'N');
  for (const z of niceTicks(0, zmax, 4)) { const p = to([-r, -r, z]); g.textAlign = 'right'; g.fillText(tickLabel(z) + ' m', p[0] - 4, p[1] + 3); }
  g.textAlign = 'left';
  g.fillText('grid ' + tickLabel(niceTicks(-r, r, 6)[1] - niceTicks(-r, r, 6)[0]) + ' m', 8, 14);
  if (P.length === 0) return;
  // ground trace, then the path
  g.strokeStyle = '#9aa3ad'; g.lineWidth = 1.5; g.beginPath();
  P.forEach((v, i) => { const p = to([v[0], v[1], 0]); if (i) g.lineTo(p[0], p[1]); else g.moveTo(p[0], p[1]); });
  g.stroke();
  g.strokeStyle = '#1e46c8'; g.lineWidth = 2; g.beginPath();
  P.forEach((v, i) => { const p = to(v); if (i) g.lineTo(p[0], p[1]); else g.moveTo(p[0], p[1]); });
  g.stroke();
  const last = P[P.length - 1];
  g.strokeStyle = '#0005'; g.setLineDash([2, 3]); line(last, [last[0], last[1], 0]); g.setLineDash([]);
  const p = to(last);
  g.fillStyle = '#c81e1e'; g.beginPath(); g.arc(p[0], p[1], 4, 0, 2 * Math.PI); g.fill();
  c.dataset.n = String(P.length);
}

function dcm(q) { // body to NED, scalar first (CONVENTIONS.md, eq. 3.15)
  const [w, x, y, z] = q;
  return [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
          [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
          [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]];
}

// The rocket in body axes (x nose, y fin A, z belly), 1 unit long.
function drawRocket(c, p) {
  const cam = S.cams.rocket;
  const [g, W, H] = sizeCanvas(c);
  g.fillStyle = '#f8fafc'; g.fillRect(0, 0, W, H);
  const k = Math.min(W, H) * 0.78, cx = W / 2, cy = H / 2;
  const to = (w) => { const q = project(w, cam); return [cx + q[0] * k, cy - q[1] * k, q[2]]; };
  const nedToWorld = (v) => [v[1], v[0], -v[2]];
  // NED reference arrows at the corner
  g.font = '11px sans-serif'; g.lineWidth = 1.5;
  const ax0 = [-0.55, -0.55, -0.4];
  for (const [v, s, col] of [[[0.15, 0, 0], 'E', '#889'], [[0, 0.15, 0], 'N', '#889'], [[0, 0, 0.15], 'Up', '#889']]) {
    const a = to(ax0), b = to([ax0[0] + v[0], ax0[1] + v[1], ax0[2] + v[2]]);
    g.strokeStyle = col; g.beginPath(); g.moveTo(a[0], a[1]); g.lineTo(b[0], b[1]); g.stroke();
    g.fillStyle = '#556'; g.fillText(s, b[0] + 2, b[1]);
  }
  if (!p) return;
  const C = dcm(p.q_ned);
  const body = (b) => nedToWorld([
    C[0][0] * b[0] + C[0][1] * b[1] + C[0][2] * b[2],
    C[1][0] * b[0] + C[1][1] * b[1] + C[1][2] * b[2],
    C[2][0] * b[0] + C[2][1] * b[1] + C[2][2] * b[2]]);
  const R = 0.045, NOSE = 0.5, SHOULDER = 0.32, TAIL = -0.5;
  const polys = []; // [points (world), fill, stroke]
  const ring = (x, r, n) => { const o = []; for (let i = 0; i < n; i++) { const a = 2 * Math.PI * i / n; o.push(body([x, r * Math.cos(a), r * Math.sin(a)])); } return o; };
  const N = 16, tail = ring(TAIL, R, N), sh = ring(SHOULDER, R, N), tip = body([NOSE, 0, 0]);
  for (let i = 0; i < N; i++) {
    const j = (i + 1) % N;
    const shade = 200 + Math.round(40 * Math.cos(2 * Math.PI * i / N));
    polys.push([[tail[i], tail[j], sh[j], sh[i]], `rgb(${shade},${shade},${shade + 10})`, '#0000']);
    polys.push([[sh[i], sh[j], tip], `rgb(${shade - 30},${shade - 40},${shade - 40})`, '#0000']);
  }
  // canards A-D: span axis s (A +y, B +z, C -y, D -z); a deflection d turns the chord
  // from x toward s x x (CONVENTIONS.md: positive deflection sense per fin)
  const spans = [[0, 1, 0], [0, 0, 1], [0, -1, 0], [0, 0, -1]];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const exaggerate = 1;
  for (let f = 0; f < 4; f++) {
    const s = spans[f], d = (p.fin[f] || 0) * exaggerate * Math.PI / 180;
    const lead = cross(s, [1, 0, 0]);
    const ch = [Math.cos(d) * 0.05, lead[1] * Math.sin(d) * 0.05, lead[2] * Math.sin(d) * 0.05];
    const xc = 0.22, pt = (r, sign) => body([xc + sign * ch[0], s[1] * r + sign * ch[1], s[2] * r + sign * ch[2]]);
    polys.push([[pt(R, 1), pt(0.15, 1), pt(0.15, -1), pt(R, -1)], FIN_COLORS[f], '#222']);
    polys.push([[body([xc, s[1] * 0.16, s[2] * 0.16])], null, null, 'ABCD'[f], FIN_COLORS[f]]);
  }
  // tail fins (fixed), between the canards
  for (let f = 0; f < 4; f++) {
    const a = Math.PI / 4 + f * Math.PI / 2, s = [0, Math.cos(a), Math.sin(a)];
    const pt = (x, r) => body([x, s[1] * r, s[2] * r]);
    polys.push([[pt(TAIL, R), pt(TAIL + 0.16, R), pt(TAIL + 0.02, 0.16), pt(TAIL - 0.02, 0.16)], '#7b8794', '#333']);
  }
  // painter's algorithm: far first
  const depth = (poly) => poly[0].reduce((a, w) => a + to(w)[2], 0) / poly[0].length;
  polys.sort((a, b) => depth(b) - depth(a));
  for (const [pts, fill, stroke, label, lcol] of polys) {
    const q = pts.map(to);
    if (label) { g.fillStyle = lcol; g.font = '600 12px sans-serif'; g.fillText(label, q[0][0] - 4, q[0][1] + 4); continue; }
    g.beginPath(); q.forEach((v, i) => i ? g.lineTo(v[0], v[1]) : g.moveTo(v[0], v[1])); g.closePath();
    g.fillStyle = fill; g.fill();
    if (stroke !== '#0000') { g.strokeStyle = stroke; g.lineWidth = 0.8; g.stroke(); }
  }
  g.fillStyle = '#556'; g.font = '11px sans-serif'; g.textAlign = 'left';
  g.fillText('t = ' + fmt(p.t, 2) + ' s  fins A-D flown (deg): ' + p.fin.map((x) => fmt(x, 2)).join(' '), 8, 14);
  c.dataset.q = p.q_ned.map((x) => x.toFixed(5)).join(',');
  c.dataset.t = String(p.t);
}

// ---------------------------------------------------------------- the page
function current() {
  if (S.follow) return S.latest || S.points[S.points.length - 1] || null;
  return S.points[Math.min(S.cursor, S.points.length - 1)] || null;
}

function shown() {
  if (S.follow) return S.points;
  return S.points.slice(0, S.cursor + 1);
}

function col(pts, f) { return pts.map(f); }

function renderPlots(pts, p) {
  const t = col(pts, (q) => q.t);
  const ev = { markers: S.events, cursor: p ? p.t : undefined };
  const one = (id, title, f, color) => plot($(id), title, 't (s)', [{ color: color || COLORS[1], x: t, y: col(pts, f) }], ev);
  one('p-alt', 'height above pad (m)', (q) => q.neu[2]);
  one('p-speed', 'speed (m/s)', (q) => q.speed);
  one('p-mach', 'Mach', (q) => q.mach);
  one('p-qbar', 'dynamic pressure (Pa)', (q) => q.qbar);
  one('p-thrust', 'thrust (N)', (q) => q.thrust, COLORS[0]);
  one('p-mass', 'mass (kg)', (q) => q.mass, COLORS[4]);
  plot($('p-att'), 'yaw, pitch, roll vs EG (deg)', 't (s)', ['yaw', 'pitch', 'roll'].map((n, i) => ({ label: n, color: COLORS[i], x: t, y: col(pts, (q) => q.eg[i]) })), ev);
  const fins = [0, 1, 2, 3].map((i) => ({ label: 'ABCD'[i], color: FIN_COLORS[i], x: t, y: col(pts, (q) => q.fin[i]) }));
  for (let i = 0; i < 4; i++) fins.push({ color: FIN_COLORS[i], x: t, y: col(pts, (q) => q.cmd ? q.cmd[i] : null), dots: true });
  plot($('p-fins'), 'fins flown (lines) / commanded as received (dots), deg', 't (s)', fins, ev);
  const sensor = (id, title, sent, truth) => {
    const s = [];
    for (let i = 0; i < 3; i++) {
      s.push({ label: 'xyz'[i] + ' truth', color: COLORS[i], x: t, y: col(pts, (q) => q[truth][i]) });
      s.push({ color: COLORS[i], x: t, y: col(pts, (q) => q[sent] ? q[sent][i] : null), dots: true });
    }
    plot($(id), title, 't (s)', s, ev);
  };
  sensor('p-acc', 'accelerometer: sent (dots) / truth (m/s²)', 'acc', 'acc_t');
  sensor('p-gyr', 'gyro: sent (dots) / truth (rad/s)', 'gyr', 'gyr_t');
  plot($('p-baro'), 'barometer: sent (dots) / truth (Pa)', 't (s)', [
    { label: 'truth', color: COLORS[0], x: t, y: col(pts, (q) => q.baro_t) },
    { label: 'sent', color: COLORS[1], x: t, y: col(pts, (q) => q.baro), dots: true }], ev);
  plot($('p-late'), 'physics tick lateness at each frame (µs)', 't (s)', [{ color: COLORS[3], x: t, y: col(pts, (q) => q.late_us), dots: true }], ev);
  const alt = col(pts, (q) => q.alt);
  plot($('p-temp'), 'altitude MSL (m) vs temperature (K)', 'T (K)', [{ color: COLORS[0], x: col(pts, (q) => q.atm[0]), y: alt }]);
  plot($('p-press'), 'altitude MSL (m) vs pressure (Pa)', 'p (Pa)', [{ color: COLORS[1], x: col(pts, (q) => q.atm[1]), y: alt }]);
  plot($('p-rho'), 'altitude MSL (m) vs density (kg/m³)', 'ρ (kg/m³)', [{ color: COLORS[2], x: col(pts, (q) => q.atm[2]), y: alt }]);
}

function renderValues(p) {
  if (!p) return;
  setText('now-t', fmt(p.t, 3));
  setText('now-mode', ['on the rail', 'free flight', 'landed'][p.mode] || '-');
  setText('v-yaw', fmt(p.eg[0], 2)); setText('v-pitch', fmt(p.eg[1], 2)); setText('v-roll', fmt(p.eg[2], 2));
  setText('v-up', fmt(p.neu[2], 1)); setText('v-alt', fmt(p.alt, 1)); setText('v-speed', fmt(p.speed, 2));
  setText('v-mach', fmt(p.mach, 4)); setText('v-qbar', fmt(p.qbar, 0)); setText('v-thrust', fmt(p.thrust, 1));
  setText('v-mass', fmt(p.mass, 3));
  for (let i = 0; i < 3; i++) {
    setText('s-a' + 'xyz'[i], p.acc ? fmt(p.acc[i], 3) : '–'); setText('t-a' + 'xyz'[i], fmt(p.acc_t[i], 3));
    setText('s-g' + 'xyz'[i], p.gyr ? fmt(p.gyr[i], 4) : '–'); setText('t-g' + 'xyz'[i], fmt(p.gyr_t[i], 4));
  }
  setText('s-p', p.baro != null ? fmt(p.baro, 1) : '–'); setText('t-p', fmt(p.baro_t, 1));
  for (let i = 0; i < 4; i++) { setText('c-' + i, p.cmd ? fmt(p.cmd[i], 3) : '–'); setText('f-' + i, fmt(p.fin[i], 3)); }
}

function renderLink() {
  const l = S.link;
  if (!l) {
    setText('failsafe', S.meta.mode === 'recorded' ? 'recorded flight' : 'no link data');
    return;
  }
  for (const k of ['frames_sent', 'commands_received', 'dropped', 'crc_errors', 'decode_errors', 'stale_commands', 'lockstep_timeouts']) setText('link-' + k, String(l[k]));
  setText('link-frame_rate_hz', fmt(l.frame_rate_hz, 1) + ' Hz');
  setText('link-command_rate_hz', fmt(l.command_rate_hz, 1) + ' Hz');
  setText('link-latency_us', l.latency_us == null ? '–' : fmt(l.latency_us, 0) + ' µs');
  setText('link-latency_run_us', l.latency_run_us == null ? '–' : fmt(l.latency_run_us, 0) + ' µs');
  setText('link-latency_max_us', l.latency_max_us == null ? '–' : fmt(l.latency_max_us, 0) + ' µs');
  setText('link-io_errors', l.send_errors + ' / ' + l.recv_errors);
  setText('link-overflows', 'tx ' + l.tx_overflow + ', log ' + l.log_overflow);
  const fs = $('failsafe');
  const st = l.board_flags == null ? 'no command yet' : l.failsafe ? 'FAILSAFE' : 'board OK';
  setText('failsafe', st + ' · ' + l.pace);
  fs.className = 'badge ' + (l.failsafe ? 'bad' : l.board_flags == null ? '' : 'ok');
  histogram($('jitter'), 'tick lateness (' + l.pace + ')', l.jitter_edges_us, l.jitter_counts);
  plot($('p-latency'), 'frame-to-command latency per display interval (µs)', 'wall time (s)', [{ color: COLORS[4], x: S.latency.map((v) => v[0]), y: S.latency.map((v) => v[1]) }]);
}

function renderEvents() {
  const ol = $('events');
  if (ol.children.length === S.events.length) return;
  ol.innerHTML = '';
  for (const e of S.events) {
    const li = document.createElement('li');
    li.textContent = fmt(e.t, 3) + ' s  ' + e.name;
    li.dataset.t = e.t;
    ol.appendChild(li);
  }
}

function render() {
  S.dirty = false;
  const live = S.meta.mode === 'live';
  const st = $('status');
  setText('title', S.meta.title ? '· ' + S.meta.title : '');
  if (live && S.done) { st.textContent = 'run finished'; st.className = 'badge done'; }
  else if (live && S.connected) { st.textContent = 'LIVE · ' + (S.meta.pace || ''); st.className = 'badge live'; }
  else if (!live && S.meta.mode) { st.textContent = 'recorded · ' + (S.meta.kind || ''); st.className = 'badge done'; }
  else { st.textContent = S.connected ? 'connected' : 'disconnected'; st.className = 'badge' + (S.connected ? '' : ' lost'); }
  const sl = $('slider');
  sl.max = String(Math.max(0, S.points.length - 1));
  if (S.follow) sl.value = sl.max;
  const pts = shown(), p = current();
  setText('slider-t', p ? fmt(p.t, 3) + ' s' : '-');
  $('live').disabled = S.follow;
  drawTrajectory($('traj'), pts, S.follow ? S.latest : null);
  drawRocket($('rocket'), p);
  renderValues(p);
  renderPlots(pts, p);
  renderLink();
  renderEvents();
  S.rendered = (S.rendered || 0) + 1;
}

function frame() {
  if (S.dirty) render();
  requestAnimationFrame(frame);
}

function start() {
  $('slider').addEventListener('input', (e) => { S.follow = false; S.cursor = +e.target.value; S.dirty = true; });
  $('live').addEventListener('click', () => { S.follow = true; S.dirty = true; });
  dragToTurn($('traj'), S.cams.traj);
  dragToTurn($('rocket'), S.cams.rocket);
  window.addEventListener('resize', () => { S.dirty = true; });
  connect();
  // Headless browsers may not run animation frames: redraw on a timer too.
  setInterval(() => { if (S.dirty) render(); }, 100);
  requestAnimationFrame(frame);
}

start();
