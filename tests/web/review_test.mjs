// Landmark review in a real browser (Debian's chromium, driven by playwright-core) on a scan the
// network refuses (the server runs an untrained network): the GUI says so and asks for the
// landmarks; the clinician sets the side and places every landmark by clicking on the scan, and
// gets a printable plate designed from exactly those landmarks.
//
//   node review_test.mjs URL SCAN TRUTH OUTDIR      (OUTDIR gets review-refused.png)
import path from 'node:path';
import fs from 'node:fs';
import { check, runInBrowser } from './browser.mjs';

const [url, scan, truthPath, outdir] = process.argv.slice(2);
if (!url || !scan || !truthPath || !outdir) { console.error('usage: node review_test.mjs URL SCAN TRUTH OUTDIR'); process.exit(2); }
const truth = JSON.parse(fs.readFileSync(truthPath, 'utf8')).landmarks;

const distance = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);

await runInBrowser(outdir, 'review-failed.png', async page => {
  await page.goto(url);
  await page.waitForSelector('#server-state:has-text("server")');
  await page.fill('#case-pseudonym', 'REVIEW-001');
  await page.selectOption('#case-type', 'uclp');
  await page.click('#create-case');
  await page.waitForSelector('#case-title:has-text("REVIEW-001")');
  await page.setInputFiles('#scan-input', scan);

  await page.waitForSelector('#review-banner:not([hidden])', { timeout: 60000 });
  check((await page.textContent('#review-banner')).includes('does not recognise'), 'the GUI says the network does not recognise the scan');
  check(await page.locator('#landmark-list li[data-state="missing"]').count() === 7, 'every landmark of the case\'s type is missing');
  await page.click('#design-button');
  check((await page.textContent('#design-stage')).startsWith('Place the missing landmarks first'),
        'Design asks for the landmarks instead of failing');
  check(await page.locator('#versions li').count() === 0, 'and starts no design');
  await page.selectOption('#param-side', 'left');
  check(await page.locator('#landmark-list li[data-landmark="cleft_left_medial"]').count() === 1, 'the list follows the side set');

  // Every landmark placed by clicking on the scan where the anatomy has it.
  for (const [name, point] of Object.entries(truth)) {
    await page.click(`#landmark-list li[data-landmark="${name}"]`);
    const [x, y] = await page.evaluate(p => window.cleftplateView.screenOf(p), point);
    await page.mouse.click(x, y);
    const placed = await page.evaluate(n => window.cleftplateReview.points[n], name);
    check(placed && distance(placed, point) < 0.5, `${name} placed ${placed ? distance(placed, point).toFixed(2) : '–'} mm from the anatomy's`);
  }
  check(await page.locator('#landmark-list li[data-state="clinician"]').count() === 7, 'all seven are the clinician\'s');
  check((await page.textContent('#review-state')).includes('complete'), 'the review says the set is complete');
  // A landmark deleted is missing again, and undo brings it back.
  await page.click('#landmark-list li[data-landmark="incisal"]');
  check(await page.getAttribute('#landmark-schematic circle[data-landmark="incisal"]', 'r') === '5' &&
        await page.locator('#landmark-schematic circle').count() === 7, 'the schematic shows where the selected landmark lies');
  await page.click('#landmark-delete');
  check(await page.getAttribute('#landmark-list li[data-landmark="incisal"]', 'data-state') === 'missing', 'a deleted landmark is missing');
  await page.click('#landmark-undo');
  check(await page.getAttribute('#landmark-list li[data-landmark="incisal"]', 'data-state') === 'clinician', 'undo brings it back');
  fs.mkdirSync(outdir, { recursive: true });
  await page.screenshot({ path: path.join(outdir, 'review-refused.png') });

  await page.click('#design-button');
  await page.waitForFunction(() => ['done', 'failed'].includes(document.getElementById('design-panel').dataset.status), null,
                             { timeout: 180000 });
  check(await page.getAttribute('#design-panel', 'data-status') === 'done', 'the design is done: ' + await page.textContent('#design-stage'));
  const bad = await page.locator('#checks li.bad').allTextContents();
  check(bad.length === 0, 'every check green' + (bad.length ? ': ' + bad.join('; ') : ''));
  const designId = await page.getAttribute('#versions li', 'data-design');
  const report = await page.evaluate(async id => (await fetch(`/api/designs/${id}/report.json`)).json(), designId);
  check(report.plate.printable, 'the plate is printable');
  check(Object.values(report.landmark_sources).every(s => s === 'given') && Object.keys(report.landmark_sources).length === 7,
        'the design used the seven placed landmarks and none of the network\'s');
  check(Object.values(report.landmark_review).every(r => r.source === 'clinician' && !Number.isNaN(Date.parse(r.at))),
        'the report records them as the clinician\'s, with when each was placed');
  check(report.cleft.type === 'uclp' && report.cleft.side === 'left', 'the plate is of the type and side set');
}, {});
