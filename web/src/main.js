// The clinicians' GUI: cases on the left, the scan and plate in the middle, the design's
// parameters, progress, checks and downloads on the right. Everything goes through the REST API
// of `cleftplate serve` (src/app/server.h).
import './style.css';
import { Viewer, colour } from './viewer.js';

const $ = id => document.getElementById(id);

// A server on another interface than 127.0.0.1 asks for a token: it comes once in the address
// (?token=…) and is kept for the tab.
const token = new URLSearchParams(location.search).get('token') || sessionStorage.getItem('cleftplate-token') || '';
if (token) sessionStorage.setItem('cleftplate-token', token);

async function api(path, options = {}) {
  const headers = Object.assign({}, options.headers || {}, token ? { Authorization: 'Bearer ' + token } : {});
  const res = await fetch('/api/' + path, Object.assign({}, options, { headers }));
  const json = (res.headers.get('content-type') || '').includes('json');
  const body = json ? await res.json() : await res.text();
  if (!res.ok) throw new Error((json && body.error) || `${res.status} ${res.statusText}`);
  return body;
}

function withToken(url) {
  return token ? url + (url.includes('?') ? '&' : '?') + 'token=' + encodeURIComponent(token) : url;
}

const state = { cases: [], current: null, scanId: null, designId: null, polling: null };
const viewer = new Viewer($('viewer'));

function element(tag, attributes = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attributes)) {
    if (k === 'class') e.className = v;
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

function mm(v, digits = 2) { return (typeof v === 'number' ? v.toFixed(digits) : '–') + ' mm'; }

// ---- cases ----

async function loadCases() {
  state.cases = (await api('cases')).cases;
  const a = await api('annotations');
  $('annotations').hidden = a.reviewed_scans === 0;
  $('annotation-count').textContent = `${a.reviewed_scans} scan${a.reviewed_scans === 1 ? '' : 's'} with reviewed landmarks`;
  $('export-command').textContent = a.export;
  $('fine-tune-command').textContent = a.fine_tune;
  const list = $('case-list');
  list.replaceChildren();
  for (const c of [...state.cases].reverse()) {
    const latest = c.latest_design ? `v${c.latest_design.version} ${c.latest_design.status}` : 'no design yet';
    const li = element('li', { 'data-case': c.id, onclick: () => openCase(c.id) },
      c.pseudonym, element('small', {}, `${c.cleft_type || 'type not recorded'} · ${c.scans} scan(s) · ${latest}`));
    if (state.current && state.current.id === c.id) li.classList.add('selected');
    list.append(li);
  }
}

async function openCase(id, { keepDesign = false } = {}) {
  const c = await api('cases/' + id);
  state.current = c;
  $('no-case').hidden = true;
  $('case-view').hidden = false;
  $('case-title').textContent = c.pseudonym + (c.cleft_type ? ` (${c.cleft_type})` : '');
  $('case-notes-text').textContent = c.notes;
  const select = $('scan-select');
  select.replaceChildren(...c.scans.map(s => element('option', { value: s.id },
    `${s.filename} · ${s.triangles.toLocaleString()} triangles · ${s.created}`)));
  if (!c.scans.some(s => s.id === state.scanId)) state.scanId = c.scans.length ? c.scans[c.scans.length - 1].id : null;
  if (state.scanId) select.value = state.scanId;
  $('parameters').disabled = !state.scanId;
  renderVersions();
  for (const li of $('case-list').children) li.classList.toggle('selected', Number(li.dataset.case) === id);
  if (!keepDesign) {
    const latest = c.designs.filter(d => d.scan_id === state.scanId).pop();
    // A case's recorded type is the default of its first design.
    if (!latest) $('param-type').value = c.cleft_type || 'auto';
    if (latest) await showDesign(latest.id); else await showScan();
  }
}

function renderVersions() {
  const list = $('versions');
  list.replaceChildren();
  for (const d of [...state.current.designs].reverse()) {
    const p = d.parameters;
    const verdict = d.status === 'done' ? (d.result.printable ? 'printable' : 'NOT printable') : d.status;
    const li = element('li', { 'data-design': d.id, onclick: () => showDesign(d.id) }, `v${d.version} · ${verdict}`,
      element('small', {}, `${p.type}${p.side !== 'auto' ? ' ' + p.side : ''} · extension ${p.buccal_extension} mm · ` +
        `thickness ${p.thickness} mm${p.include_premaxilla ? ' · premaxilla' : ''}${p.follow_hollows ? ' · hollows followed' : ''}${p.nasal_stent ? ' · stent' : ''}`));
    li.classList.toggle('selected', d.id === state.designId);
    list.append(li);
  }
}

$('new-case').addEventListener('submit', async event => {
  event.preventDefault();
  try {
    const c = await api('cases', { method: 'POST', headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ pseudonym: $('case-pseudonym').value.trim(), notes: $('case-notes').value, cleft_type: $('case-type').value }) });
    $('new-case').reset();
    state.scanId = null;
    await loadCases();
    await openCase(c.id);
  } catch (e) { alert('The case was not created: ' + e.message); }
});

// ---- scans ----

async function upload(file) {
  if (!state.current) return;
  const form = new FormData();
  form.append('scan', file, file.name);
  $('upload-state').textContent = `uploading ${file.name} (${(file.size / 1048576).toFixed(1)} MB)…`;
  $('upload-state').className = 'muted';
  try {
    const scan = await api(`cases/${state.current.id}/scans`, { method: 'POST', body: form });
    $('upload-state').textContent = `${scan.filename}: ${scan.triangles.toLocaleString()} triangles`;
    state.scanId = scan.id;
    state.designId = null;
    await openCase(state.current.id, { keepDesign: true });
    await showScan();
    await loadCases();
  } catch (e) {
    $('upload-state').textContent = 'The scan was not taken: ' + e.message;
    $('upload-state').className = 'error';
  }
}

$('scan-input').addEventListener('change', e => { if (e.target.files.length) upload(e.target.files[0]); e.target.value = ''; });
const drop = $('drop-zone');
drop.addEventListener('dragover', e => { e.preventDefault(); drop.classList.add('over'); });
drop.addEventListener('dragleave', () => drop.classList.remove('over'));
drop.addEventListener('drop', e => {
  e.preventDefault();
  drop.classList.remove('over');
  if (e.dataTransfer.files.length) upload(e.dataTransfer.files[0]);
});
$('scan-select').addEventListener('change', async e => {
  state.scanId = Number(e.target.value);
  state.designId = null;
  await showScan();
});

async function showScan() {
  state.designId = null;
  setDesignPanel(null);
  if (!state.scanId) { viewer.clear(); viewer.draw(); $('review').hidden = true; return; }
  showView(await api(`scans/${state.scanId}/view.json`));
  await reviewLandmarks(state.scanId);
}

// ---- landmark review ----
// The network's landmarks appear on the scan as soon as it is shown; the clinician moves, places
// and deletes them, and Design uses the set as reviewed. Where the network does not recognise
// the scan, every landmark is placed by hand.

const common = ['tuberosity_right', 'canine_right', 'incisal', 'canine_left', 'tuberosity_left'];
function landmarkNames(type, side) {
  if (type === 'uclp') return [...common, `cleft_${side}_medial`, `cleft_${side}_lateral`];
  if (type === 'bclp') return [...common, 'cleft_left_medial', 'cleft_left_lateral', 'cleft_right_medial', 'cleft_right_lateral'];
  return [...common, 'cleft_apex'];
}

// Where each landmark lies on a jaw seen from below (anterior up, the patient's left on the right).
const schematic = {
  tuberosity_right: [14, 82], canine_right: [22, 38], incisal: [60, 10], canine_left: [98, 38], tuberosity_left: [106, 82],
  cleft_right_medial: [47, 13], cleft_right_lateral: [33, 21], cleft_left_medial: [73, 13], cleft_left_lateral: [87, 21],
  cleft_apex: [60, 48],
};

function drawSchematic(names) {
  const svg = $('landmark-schematic');
  for (const dot of svg.querySelectorAll('circle')) dot.remove();
  for (const name of names) {
    const [x, y] = schematic[name];
    const dot = document.createElementNS('http://www.w3.org/2000/svg', 'circle');
    const selected = name === review.selected;
    dot.setAttribute('cx', x);
    dot.setAttribute('cy', y);
    dot.setAttribute('r', selected ? 5 : 3);
    dot.setAttribute('fill', selected ? '#f0c020' : !review.points[name] ? '#ffffff' : review.sources[name] === 'clinician' ? '#20a040' : '#d01010');
    dot.setAttribute('stroke', '#333');
    dot.setAttribute('stroke-width', '0.6');
    dot.dataset.landmark = name;
    svg.append(dot);
  }
}

const review = { scanId: null, prediction: null, points: {}, sources: {}, moved: {}, selected: null, undo: [], redo: [] };
window.cleftplateReview = review;  // for automation: the reviewed set as the page holds it

/// The type and side the review follows: the ones set, else the network's, else the case's recorded type.
function reviewDiagnosis() {
  const p = review.prediction;
  const predicted = p && p.jaw && p.cleft ? p.cleft : null;
  let type = $('param-type').value;
  if (type === 'auto') type = predicted ? predicted.type : (state.current && state.current.cleft_type) || 'uclp';
  let side = $('param-side').value;
  if (side === 'auto') side = predicted && predicted.type === 'uclp' && predicted.side !== 'none' ? predicted.side : 'left';
  return { type, side };
}

async function reviewLandmarks(scanId) {
  $('review').hidden = false;
  const units = $('param-units').value;
  // The scan under review already (shown again, or in other units after edits by hand): its review
  // goes on, edits and all.
  if (review.scanId === scanId && review.prediction && (review.units === units || reviewEdited())) {
    if (review.prediction.view) viewer.orient(review.prediction.view);
    renderReview();
    return;
  }
  const request = `${scanId}|${units}`;
  if (review.pending === request) return;
  review.pending = request;
  $('review-state').textContent = 'the network is looking…';
  $('landmark-list').replaceChildren();
  let prediction;
  try {
    prediction = await api(`scans/${scanId}/landmarks`, {
      method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify({ units }),
    });
  } catch (e) {
    prediction = { jaw: false, why: e.message, landmarks: {} };
  }
  if (review.pending === request) review.pending = null;
  if (state.scanId !== scanId || $('param-units').value !== units) return;
  Object.assign(review, { scanId, units, prediction, points: {}, sources: {}, moved: {}, when: {}, selected: null, undo: [], redo: [] });
  // A jaw whose type is unclear keeps the network's landmarks for review; a refused scan has none.
  const candidates = prediction.jaw || prediction.unsure ? (prediction.all_landmarks || prediction.landmarks || {}) : {};
  const now = new Date().toISOString();
  for (const [name, p] of Object.entries(candidates)) {
    review.points[name] = p;
    review.sources[name] = 'network';
    review.when[name] = now;
  }
  if (prediction.view) viewer.orient(prediction.view);  // the palate from below, as in dental CAD
  const banner = $('review-banner');
  banner.hidden = prediction.jaw;
  banner.textContent = prediction.jaw ? '' : /--units/.test(prediction.why || '')
    ? `This scan's size does not fit the units chosen (${prediction.why.replace(/^[^:]*: /, '').replace(/;.*/, '')}). ` +
      'Choose its units under Scan units: the network looks at it again.'
    : prediction.unsure
    ? `The network is unsure of this scan (${prediction.why}). Set the type and side, and check every landmark.`
    : `The network does not recognise this scan (${prediction.why}). ` +
      'Set the type and place every landmark: select it in the list, then click on the scan.';
  renderReview();
}

function snapshot() { return JSON.stringify({ points: review.points, sources: review.sources, moved: review.moved, when: review.when }); }
function restore(text) { Object.assign(review, JSON.parse(text)); renderReview(); }
function remember() { review.undo.push(snapshot()); review.redo = []; }

function distance(a, b) { return Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]); }

function setPoint(name, p) {
  review.points[name] = p;
  review.sources[name] = 'clinician';
  const network = review.prediction && (review.prediction.jaw || review.prediction.unsure) && (review.prediction.all_landmarks || {})[name];
  review.moved[name] = network ? distance(network, p) : null;
  review.when[name] = new Date().toISOString();
}

function renderReview() {
  const { type, side } = reviewDiagnosis();
  const names = landmarkNames(type, side);
  const list = $('landmark-list');
  list.replaceChildren();
  const presence = (review.prediction && review.prediction.presence) || {};
  let missing = 0;
  for (const name of names) {
    const placed = review.points[name];
    const state = !placed ? 'missing' : review.sources[name];
    missing += !placed;
    const detail = !placed ? 'missing' : state === 'network'
      ? `network${typeof presence[name] === 'number' ? ` ${(100 * presence[name]).toFixed(0)} %` : ''}`
      : `clinician${typeof review.moved[name] === 'number' ? `, moved ${review.moved[name].toFixed(1)} mm` : ', placed'}`;
    const li = element('li', { 'data-landmark': name, 'data-state': state, onclick: () => { review.selected = name; renderReview(); } },
      name.replace(/_/g, ' '), element('small', {}, detail));
    li.classList.toggle('selected', review.selected === name);
    list.append(li);
  }
  const p = review.prediction;
  $('review-state').textContent = `${type}${type === 'uclp' ? ' ' + side : ''}` +
    (p && p.jaw ? ` · network ${p.cleft.type}${p.cleft.side && p.cleft.side !== 'none' ? ' ' + p.cleft.side : ''} (confidence ${(100 * p.confidence).toFixed(0)} %)` : '') +
    (missing ? ` · ${missing} missing` : ' · complete');
  $('landmark-undo').disabled = !review.undo.length;
  $('landmark-redo').disabled = !review.redo.length;
  $('landmark-delete').disabled = !review.selected || !review.points[review.selected];
  drawSchematic(names);
  const shown = {};
  for (const name of names) if (review.points[name]) shown[name] = review.points[name];
  const clinician = {};
  for (const name of names) clinician[name] = review.sources[name] === 'clinician';
  viewer.setLandmarks(shown, { selected: review.selected, clinician });
}

/// The reviewed set for a design: the landmarks of the type as they stand, and who placed each.
function reviewedLandmarks() {
  if (review.scanId !== state.scanId || !review.prediction) return {};
  const { type, side } = reviewDiagnosis();
  const landmarks = {}, landmark_review = {};
  for (const name of landmarkNames(type, side)) {
    if (!review.points[name]) continue;
    landmarks[name] = review.points[name];
    landmark_review[name] = { source: review.sources[name], at: review.when[name] };
    if (typeof review.moved[name] === 'number') landmark_review[name].moved_mm = review.moved[name];
  }
  return { landmarks, landmark_review };
}

viewer.enableEditing({
  onPlace: p => {
    if (!review.selected || review.scanId !== state.scanId || state.designId) return;
    remember();
    setPoint(review.selected, p);
    renderReview();
  },
  onMove: (name, p) => {
    if (!review.dragging) { remember(); review.dragging = true; }
    setPoint(name, p);
    review.selected = name;
    renderReview();
  },
  onMoved: () => { review.dragging = false; renderReview(); },
});
$('landmark-delete').addEventListener('click', () => {
  if (!review.selected || !review.points[review.selected]) return;
  remember();
  delete review.points[review.selected];
  delete review.sources[review.selected];
  delete review.moved[review.selected];
  delete review.when[review.selected];
  renderReview();
});
$('landmark-undo').addEventListener('click', () => {
  if (!review.undo.length) return;
  review.redo.push(snapshot());
  restore(review.undo.pop());
});
$('landmark-redo').addEventListener('click', () => {
  if (!review.redo.length) return;
  review.undo.push(snapshot());
  restore(review.redo.pop());
});
for (const id of ['param-type', 'param-side']) $(id).addEventListener('change', () => { if (review.prediction) renderReview(); });
// Other units are another scan to the network: a review with nothing placed or moved by hand yet
// starts again (a clinician's edits are kept, with the units they were made in).
function reviewEdited() { return Object.values(review.sources).some(source => source === 'clinician'); }
$('param-units').addEventListener('change', () => {
  if (state.scanId && review.scanId === state.scanId && !reviewEdited()) reviewLandmarks(state.scanId);
});
window.cleftplateView = { screenOf: p => viewer.screenOf(p) };  // for automation: where a point shows

// ---- parameters and designs ----

for (const [input, output] of [['buccal-extension', 'buccal-extension-value'], ['thickness', 'thickness-value']]) {
  const show = () => { $(output).textContent = Number($(input).value).toFixed(1) + ' mm'; };
  $(input).addEventListener('input', show);
  show();
}

function parameters() {
  return Object.assign({
    type: $('param-type').value, side: $('param-side').value,
    buccal_extension: Number($('buccal-extension').value), thickness: Number($('thickness').value),
    include_premaxilla: $('param-premaxilla').checked, follow_hollows: $('param-hollows').checked,
    nasal_stent: $('param-stent').checked,
    units: $('param-units').value,
  }, reviewedLandmarks());
}

function setParameters(p) {
  $('param-type').value = p.type;
  $('param-side').value = p.side;
  $('buccal-extension').value = p.buccal_extension;
  $('thickness').value = p.thickness;
  $('param-premaxilla').checked = p.include_premaxilla;
  $('param-hollows').checked = Boolean(p.follow_hollows);
  $('param-stent').checked = p.nasal_stent;
  $('param-units').value = p.units || 'auto';
  for (const id of ['buccal-extension', 'thickness']) $(id).dispatchEvent(new Event('input'));
}

/// Why the reviewed set cannot make a design yet ('' when it can): where the network does not
/// recognise the scan, the clinician places the landmarks first.
function reviewIncomplete() {
  if (review.scanId !== state.scanId || !review.prediction || review.prediction.jaw) return '';
  const { type, side } = reviewDiagnosis();
  const missing = landmarkNames(type, side).filter(name => !review.points[name]);
  return missing.length ? `Place the missing landmarks first: ${missing.map(n => n.replace(/_/g, ' ')).join(', ')}.` : '';
}

$('design-button').addEventListener('click', async () => {
  if (!state.current || !state.scanId) return;
  const incomplete = reviewIncomplete();
  if (incomplete) {
    $('design-stage').textContent = incomplete;
    $('design-stage').className = 'error';
    return;
  }
  try {
    const d = await api(`cases/${state.current.id}/designs`, { method: 'POST', headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ scan_id: state.scanId, parameters: parameters() }) });
    state.designId = d.id;
    setDesignPanel(d);
    await openCase(state.current.id, { keepDesign: true });
    follow(d.id);
  } catch (e) {
    $('design-stage').textContent = 'The design was not started: ' + e.message;
    $('design-stage').className = 'error';
  }
});

function follow(id) {
  clearInterval(state.polling);
  state.polling = setInterval(async () => {
    try {
      const d = await api('designs/' + id);
      if (state.designId !== id) { clearInterval(state.polling); return; }
      setDesignPanel(d);
      if (d.status === 'done' || d.status === 'failed') {
        clearInterval(state.polling);
        await openCase(state.current.id, { keepDesign: true });
        await loadCases();
        if (d.status === 'done') showView(await api(`designs/${id}/view.json`));
      }
    } catch (e) {
      $('design-stage').textContent = 'Lost the server: ' + e.message;
    }
  }, 400);
}

async function showDesign(id) {
  const d = await api('designs/' + id);
  state.designId = id;
  if (d.scan_id !== state.scanId) { state.scanId = d.scan_id; $('scan-select').value = d.scan_id; }
  setParameters(d.parameters);
  setDesignPanel(d);
  renderVersions();
  if (d.status === 'done') showView(await api(`designs/${id}/view.json`));
  else if (d.status === 'queued' || d.status === 'running') follow(id);
}

function setDesignPanel(d) {
  const panel = $('design-panel');
  panel.dataset.status = d ? d.status : 'none';
  $('design-progress').value = d ? d.progress : 0;
  $('design-stage').className = d && d.status === 'failed' ? 'error' : 'muted';
  $('design-stage').textContent = !d ? '' : d.status === 'failed' ? 'failed: ' + d.error
    : d.status === 'done' ? `v${d.version} designed in ${d.result.timings_s.total.toFixed(1)} s`
    : d.status === 'queued' ? 'waiting for a free worker…' : d.stage || 'starting…';
  const checks = $('checks');
  checks.replaceChildren();
  $('downloads').hidden = !(d && d.status === 'done');
  $('legend').hidden = true;
  if (!d || d.status !== 'done') return;
  const r = d.result, t = d.parameters.thickness;
  const item = (ok, text) => checks.append(element('li', { class: ok ? 'ok' : 'bad' }, text));
  item(r.closed, 'closed');
  item(r.manifold, 'manifold');
  item(r.self_intersections === 0, `${r.self_intersections} self-intersections`);
  const th = r.thickness_mm;
  item(th.p5 >= 0.85 * t && Math.abs(th.median - t) <= 0.1 * t, `thickness p5 ${mm(th.p5)}, median ${mm(th.median)} (asked ${t.toFixed(1)})`);
  item(r.fit_mm.median <= 0.1, `ridge fit median ${mm(r.fit_mm.median)}, p95 ${mm(r.fit_mm.p95)}`);
  item(r.fit_mm.max_penetration <= 0.05, `deepest penetration ${mm(r.fit_mm.max_penetration)}`);
  item(r.printable, r.printable ? 'printable' : 'NOT printable');
  for (const p of r.problems) item(false, p);
  for (const w of r.warnings) checks.append(element('li', { class: 'warn' }, 'warning: ' + w));
  const cleft = r.cleft;
  checks.append(element('li', { class: 'muted' }, `${cleft.type}${cleft.side ? ' ' + cleft.side : ''}` +
    (typeof cleft.confidence === 'number' ? ` (confidence ${(100 * cleft.confidence).toFixed(1)} %)` : ` (${cleft.source})`)));
  $('download-stl').href = withToken(`/api/designs/${d.id}/plate.stl`);
  $('download-report').href = withToken(`/api/designs/${d.id}/report.html`);
  drawLegend();
}

// ---- view controls ----

function showView(data) {
  viewer.show(data);
  drawLegend();
}

function drawLegend() {
  const data = viewer.data;
  const on = $('show-fit').checked && data && data.scales;
  $('legend').hidden = !on;
  if (!on) return;
  const canvas = $('legend').querySelector('canvas'), ctx = canvas.getContext('2d');
  for (let x = 0; x < canvas.width; ++x) {
    ctx.fillStyle = 'rgb(' + colour(x / (canvas.width - 1)).map(v => Math.round(255 * v)).join(',') + ')';
    ctx.fillRect(x, 0, 1, canvas.height);
  }
  $('legend-lo').textContent = mm(data.scales.fit[0]);
  $('legend-hi').textContent = mm(data.scales.fit[1]);
}

function viewOptions() {
  viewer.set({ scan: $('show-scan').checked, plate: $('show-plate').checked, landmarks: $('show-landmarks').checked,
               fit: $('show-fit').checked, opacity: Number($('plate-opacity').value) });
  drawLegend();
}
for (const id of ['show-scan', 'show-plate', 'show-landmarks', 'show-fit', 'plate-opacity']) $(id).addEventListener('input', viewOptions);

// ---- start ----

(async () => {
  try {
    const health = await api('health');
    $('server-state').textContent = `server ${health.version} · ${health.workers} worker(s)`;
    await loadCases();
    if (state.cases.length) await openCase(state.cases[state.cases.length - 1].id);
  } catch (e) {
    $('server-state').textContent = 'no server: ' + e.message;
    $('server-state').className = 'error';
  }
})();
