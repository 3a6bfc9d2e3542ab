// The web GUI in a real browser (Debian's chromium, driven by playwright-core): a clinician
// creates a case, uploads a phantom scan (chosen, then dropped), sets the buccal extension to 1 mm, designs, waits for
// the progress bar, sees the checks green and downloads the STL.
//
//   node gui_test.mjs URL SCAN OUTDIR INCHES [SCAN…]   (OUTDIR gets gui.png, the downloaded plate.stl
//       and review-NAME.png of the landmark review of each SCAN; INCHES is SCAN in inches)
import path from 'node:path';
import fs from 'node:fs';
import { check, runInBrowser } from './browser.mjs';

const [url, scan, outdir, inches, ...reviewScans] = process.argv.slice(2);
if (!url || !scan || !outdir || !inches) { console.error('usage: node gui_test.mjs URL SCAN OUTDIR INCHES [SCAN…]'); process.exit(2); }


await runInBrowser(outdir, 'gui-failed.png', async page => {
  await page.goto(url);
  await page.waitForSelector('#server-state:has-text("server")');

  await page.fill('#case-pseudonym', 'GUI-001');
  await page.selectOption('#case-type', 'uclp');
  await page.fill('#case-notes', 'browser test');
  await page.click('#create-case');
  await page.waitForSelector('#case-title:has-text("GUI-001")');
  check(await page.locator('#case-list li').count() >= 1, 'the new case is listed');

  await page.setInputFiles('#scan-input', scan);
  await page.waitForFunction(() => document.querySelectorAll('#scan-select option').length === 1, null, { timeout: 60000 });
  check(/^scan\.stl · [\d,]+ triangles/.test(await page.locator('#scan-select option').textContent()),
        'the uploaded scan is the case\'s scan, with its triangle count');

  // A second scan dropped on the drop zone, as from the file manager.
  const scanBase64 = fs.readFileSync(scan).toString('base64');
  await page.evaluate(async ([data, name]) => {
    const file = new File([Uint8Array.from(atob(data), c => c.charCodeAt(0))], name);
    const transfer = new DataTransfer();
    transfer.items.add(file);
    document.getElementById('drop-zone').dispatchEvent(new DragEvent('drop', { dataTransfer: transfer, bubbles: true, cancelable: true }));
  }, [scanBase64, 'dropped.stl']);
  await page.waitForFunction(() => document.querySelectorAll('#scan-select option').length > 1, null, { timeout: 60000 });
  check(await page.locator('#scan-select option').count() === 2, 'a dropped scan is the case\'s second scan');
  check((await page.locator('#scan-select option:checked').textContent()).startsWith('dropped.stl'), 'the dropped scan is selected');

  // Landmark review: the network's landmarks of the selected scan are listed and drawn; the
  // clinician drags one over the surface.
  await page.waitForFunction(() => document.querySelectorAll('#landmark-list li[data-state="network"]').length === 7,
                             null, { timeout: 60000 });
  check((await page.textContent('#review-state')).includes('uclp left'), 'the review follows the case\'s type and the network\'s side');
  const name = 'canine_left';
  const before = await page.evaluate(n => window.cleftplateReview.points[n], name);
  const [x, y] = await page.evaluate(p => window.cleftplateView.screenOf(p), before);
  await page.mouse.move(x, y);
  await page.mouse.down();
  for (let k = 1; k <= 5; ++k) await page.mouse.move(x + 2 * k, y + k);
  await page.mouse.up();
  const row = page.locator(`#landmark-list li[data-landmark="${name}"]`);
  check(await row.getAttribute('data-state') === 'clinician', 'the dragged landmark is the clinician\'s');
  const moved = await page.evaluate(n => window.cleftplateReview.moved[n], name);
  const after = await page.evaluate(n => window.cleftplateReview.points[n], name);
  check(moved > 0.3 && moved < 5, `it moved ${moved.toFixed(2)} mm over the surface`);
  check((await row.textContent()).includes('moved'), 'the list says how far: ' + await row.textContent());
  fs.mkdirSync(outdir, { recursive: true });
  await page.screenshot({ path: path.join(outdir, 'review-uclp.png') });
  await page.click('#landmark-undo');
  check(await row.getAttribute('data-state') === 'network', 'undo puts it back');
  await page.click('#landmark-redo');
  check(await row.getAttribute('data-state') === 'clinician', 'redo moves it again');

  // The range input takes keyboard steps of 0.5 mm, as a user would move it.
  await page.focus('#buccal-extension');
  await page.keyboard.press('ArrowRight');
  await page.keyboard.press('ArrowRight');
  check((await page.textContent('#buccal-extension-value')) === '1.0 mm', 'buccal extension set to 1 mm');

  await page.click('#design-button');
  let progressed = false;
  const started = Date.now();
  for (;;) {
    const status = await page.getAttribute('#design-panel', 'data-status');
    const value = Number(await page.locator('#design-progress').evaluate(e => e.value));
    if (value > 0 && value < 1) progressed = true;
    if (status === 'done' || status === 'failed') break;
    if (Date.now() - started > 180000) throw new Error('FAILED: the design did not finish in 180 s');
    await page.waitForTimeout(200);
  }
  check(await page.getAttribute('#design-panel', 'data-status') === 'done', 'the design is done: ' + await page.textContent('#design-stage'));
  check(progressed, 'the progress bar moved before the end');
  check(Number(await page.locator('#design-progress').evaluate(e => e.value)) === 1, 'the progress bar is full');
  const checks = await page.locator('#checks li.ok, #checks li.bad').allTextContents();
  const bad = await page.locator('#checks li.bad').allTextContents();
  check(checks.length >= 6 && bad.length === 0, `all ${checks.length} checks green (${bad.join('; ') || 'none red'})`);
  check((await page.textContent('#versions')).includes('v1'), 'the design is listed as version 1');
  await page.waitForSelector('#annotations:not([hidden])');
  check((await page.textContent('#annotation-count')).startsWith('1 scan'), 'the clinic has one scan with reviewed landmarks');
  check((await page.textContent('#fine-tune-command')).includes('cleftplate train --fine-tune'), 'and the command to fine-tune on them');
  // The design used the reviewed set: the moved landmark where the clinician left it, on record.
  const designId = await page.getAttribute('#versions li', 'data-design');
  const report = await page.evaluate(async id => (await fetch(`/api/designs/${id}/report.json`)).json(), designId);
  const used = report.landmarks[name];
  check(Math.hypot(used[0] - after[0], used[1] - after[1], used[2] - after[2]) < 1e-6,
        'the report lists the moved landmark at its new place');
  check(report.landmark_review[name].source === 'clinician' && Math.abs(report.landmark_review[name].moved_mm - moved) < 1e-9 &&
        report.landmark_review.incisal.source === 'network', 'the report records who placed each landmark and how far it moved');
  const parameters = await page.textContent('#versions li');
  check(parameters.includes('extension 1 mm'), 'version 1 records the 1 mm extension');

  await page.check('#show-fit');
  await page.waitForSelector('#legend:not([hidden])');
  await page.waitForTimeout(300);
  fs.mkdirSync(outdir, { recursive: true });
  await page.screenshot({ path: path.join(outdir, 'gui.png') });

  const [download] = await Promise.all([page.waitForEvent('download'), page.click('#download-stl')]);
  const stl = path.join(outdir, 'plate.stl');
  await download.saveAs(stl);
  const bytes = fs.readFileSync(stl);
  const triangles = bytes.readUInt32LE(80);
  check(bytes.length === 84 + 50 * triangles && triangles > 1000, `the downloaded STL is binary with ${triangles} triangles`);
  check(download.suggestedFilename() === 'GUI-001-v1-plate.stl', 'the download is named after the case and version');
  // The same scan in inches: the review says its size does not fit millimetres; told the
  // units, the network reads it.
  await page.selectOption('#param-type', 'auto');
  const uploaded = await page.locator('#scan-select option').count();
  await page.setInputFiles('#scan-input', inches);
  await page.waitForFunction(n => document.querySelectorAll('#scan-select option').length > n, uploaded, { timeout: 60000 });
  await page.waitForFunction(() => window.cleftplateReview.scanId === Number(document.getElementById('scan-select').value),
                             null, { timeout: 60000 });
  const banner = await page.textContent('#review-banner');
  check(await page.isVisible('#review-banner') && banner.includes('Scan units') && banner.includes('units across'),
        'a scan in inches: the review asks for its units: ' + banner);
  await page.selectOption('#param-units', 'in');
  await page.waitForFunction(() => window.cleftplateReview.units === 'in' &&
                                   document.querySelectorAll('#landmark-list li[data-state="network"]').length === 7,
                             null, { timeout: 60000 });
  check(await page.isHidden('#review-banner'), 'told the units, the network reads it and the banner goes');
  check((await page.textContent('#review-state')).includes('uclp left'), 'as the same uclp left: ' + await page.textContent('#review-state'));
  await page.selectOption('#param-units', 'auto');

  // The review of other types (pictures for the record): the network's landmarks of each.
  for (const other of reviewScans) {
    const count = await page.locator('#scan-select option').count();
    await page.setInputFiles('#scan-input', other);
    await page.waitForFunction(n => document.querySelectorAll('#scan-select option').length > n, count, { timeout: 60000 });
    await page.waitForFunction(() => window.cleftplateReview.scanId === Number(document.getElementById('scan-select').value) &&
                                     document.querySelectorAll('#landmark-list li[data-state="network"]').length >= 6 &&
                                     document.querySelectorAll('#landmark-list li[data-state="missing"]').length === 0,
                               null, { timeout: 60000 });
    const name = path.basename(other, path.extname(other));
    check((await page.textContent('#review-state')).startsWith(name), `the review of ${name} follows the network's type: ` +
          await page.textContent('#review-state'));
    await page.waitForTimeout(200);
    await page.screenshot({ path: path.join(outdir, `review-${name}.png`) });
  }
}, { acceptDownloads: true });
