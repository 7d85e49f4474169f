// The operator page: live state by server-sent events from /api/events, the plot drawn
// on a canvas here (no external script: nothing leaves the machine).
'use strict';
const $ = (id) => document.getElementById(id);
let samples = [];          // [t_s, relative velocity, setpoint]
let windowS = 60;
let allowCommands = false;

function fmt(x) { return (x === null || x === undefined) ? '-' : Number(x).toPrecision(4); }

function apply(doc) {
  windowS = doc.window_s || windowS;
  $('window').textContent = windowS;
  for (const s of doc.samples) samples.push(s);
  if (samples.length) {
    const t0 = samples[samples.length - 1][0] - windowS;
    let i = 0;
    while (i < samples.length && samples[i][0] < t0) i++;
    if (i) samples = samples.slice(i);
  }
  const l = doc.latest || {};
  if (l.mode !== undefined) {
    $('mode').textContent = l.mode;
    $('mode').className = l.mode;
    const f = $('faults');
    f.innerHTML = '';
    f.className = l.faults.length ? '' : 'none';
    for (const name of (l.faults.length ? l.faults : ['none'])) {
      const li = document.createElement('li'); li.textContent = name; f.appendChild(li);
    }
    $('kp').textContent = fmt(l.kp); $('ki').textContent = fmt(l.ki); $('kd').textContent = fmt(l.kd);
    $('rev').textContent = l.gains_revision;
  }
  allowCommands = !!doc.allow_commands;
  $('ro').textContent = allowCommands ? '' : '(read-only)';
  for (const b of document.querySelectorAll('button')) b.disabled = !allowCommands;
  draw();
}

function draw() {
  const c = $('plot'), g = c.getContext('2d'), W = c.width, H = c.height;
  g.clearRect(0, 0, W, H);
  g.strokeStyle = '#334'; g.lineWidth = 1;
  g.beginPath(); g.moveTo(0, H / 2); g.lineTo(W, H / 2); g.stroke();
  if (samples.length < 2) return;
  const tEnd = samples[samples.length - 1][0], tStart = tEnd - windowS;
  let lim = 0.05;
  for (const s of samples) for (const v of [s[1], s[2]]) if (v !== null) lim = Math.max(lim, Math.abs(v));
  lim *= 1.1;
  const x = (t) => (t - tStart) / windowS * W, y = (v) => H / 2 - v / lim * (H / 2);
  g.fillStyle = '#99a'; g.font = '11px sans-serif';
  g.fillText('+' + lim.toFixed(2), 4, 12); g.fillText('-' + lim.toFixed(2), 4, H - 4);
  for (const [k, color, width] of [[1, '#40a0ff', 2], [2, '#f0a030', 1.5]]) {
    g.strokeStyle = color; g.lineWidth = width; g.beginPath();
    let pen = false;
    for (const s of samples) {
      if (s[k] === null) { pen = false; continue; }
      if (pen) g.lineTo(x(s[0]), y(s[k])); else g.moveTo(x(s[0]), y(s[k]));
      pen = true;
    }
    g.stroke();
  }
}

function connect() {
  const es = new EventSource('/api/events');
  es.onopen = () => { $('link').textContent = 'live'; };
  es.onmessage = (ev) => { apply(JSON.parse(ev.data)); };
  es.onerror = () => { $('link').textContent = 'disconnected, retrying'; };
}

for (const b of document.querySelectorAll('button')) {
  b.addEventListener('click', async () => {
    if (!allowCommands) return;
    const r = await fetch('/api/mode', {method: 'POST', headers: {'Content-Type': 'application/json'},
                                        body: JSON.stringify({mode: b.dataset.mode})});
    const doc = await r.json();
    $('answer').textContent = doc.error || ((doc.success ? 'ok: ' : 'refused: ') + doc.message);
  });
}
connect();
