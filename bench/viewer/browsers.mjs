// Keeps N pages of a torquelab-viewer open in one headless chromium (Debian's, puppeteer-core) for
// S seconds, then prints each page's frames applied per second: bench/viewer/run's "3 browsers".
//   node bench/viewer/browsers.mjs URL N S
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { createRequire } from 'node:module';
// The project's npm packages live in tools/npm (scripts/setup: npm ci there), not at the top.
const puppeteer = createRequire(new URL('../../tools/npm/package.json', import.meta.url))('puppeteer-core');

const [url, n, secs] = [process.argv[2], Number(process.argv[3] ?? 3), Number(process.argv[4] ?? 30)];
const profile = mkdtempSync(join(tmpdir(), 'torquelab-viewer-bench-'));
const browser = await puppeteer.launch({
  executablePath: process.env.TORQUELAB_CHROMIUM ?? '/usr/bin/chromium', headless: true, userDataDir: profile,
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
    '--disable-component-update', '--disable-sync', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
});
try {
  const pages = [];
  for (let i = 0; i < n; i++) {
    const p = await browser.newPage();
    await p.setViewport({ width: 800, height: 500 });
    await p.goto(url, { waitUntil: 'load' });
    pages.push(p);
  }
  console.log(`browsers: ${n} pages open on ${url} (chromium pid ${browser.process().pid})`);
  const count = () => Promise.all(pages.map((p) => p.evaluate(() => window.torquelabViewer ? window.torquelabViewer.applied().frames : 0)));
  await new Promise((r) => setTimeout(r, 3000));
  const c0 = await count(), t0 = Date.now();
  await new Promise((r) => setTimeout(r, Math.max(1, secs - 3) * 1000));
  const c1 = await count(), dt = (Date.now() - t0) / 1000;
  console.log(`browsers: frames applied per second, per page: ${c1.map((c, i) => ((c - c0[i]) / dt).toFixed(1)).join(', ')}`);
} finally {
  await browser.close();
  rmSync(profile, { recursive: true, force: true });
}
