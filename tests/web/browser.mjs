// Shared by the browser tests: Debian's chromium driven by playwright-core (from web/'s npm
// packages), one page, a check that prints its line, and a run that saves a screenshot and exits
// non-zero when anything failed.
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';
import path from 'node:path';
import fs from 'node:fs';

const web = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../../web');
const { chromium } = createRequire(path.join(web, 'package.json'))('playwright-core');

export function check(condition, message) {
  if (!condition) throw new Error('FAILED: ' + message);
  console.log('ok: ' + message);
}

/// Runs `body(page)` on a fresh page of a 1400×900 window; a script error on the page fails the
/// run; on failure OUTDIR/FAILED_PICTURE shows the page as it was. Exits the process.
export async function runInBrowser(outdir, failedPicture, body, pageOptions = {}) {
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
           '--disable-component-update', '--disable-sync', '--use-gl=swiftshader', '--enable-unsafe-swiftshader'],
  });
  let failed = false;
  const page = await browser.newPage(Object.assign({ viewport: { width: 1400, height: 900 } }, pageOptions));
  const errors = [];
  page.on('pageerror', e => errors.push(e.message));
  try {
    await body(page);
    check(errors.length === 0, 'no script errors on the page' + (errors.length ? ': ' + errors.join('; ') : ''));
  } catch (e) {
    failed = true;
    console.error(e.message);
    try { fs.mkdirSync(outdir, { recursive: true }); await page.screenshot({ path: path.join(outdir, failedPicture) }); } catch {}
  } finally {
    await browser.close();
  }
  process.exit(failed ? 1 : 0);
}
