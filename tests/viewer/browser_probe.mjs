// Loads the torquelab-viewer page in Debian's chromium (headless, driven by puppeteer-core: no
// browser download) and prints, as one JSON line, what the page applied and what the screenshot
// shows. The C++ test (test_viewer.cpp) judges it against the joint states it received itself.
//
//   node browser_probe.mjs URL [--seq N] [--seek T | --seek-phase NAME:F] [--malformed N] [--screenshot FILE]
//                              [--camera x,y,z,tx,ty,tz] [--timeout S]
//   --seq N        wait until the page has applied joint state N (live)
//   --seek T       move the time slider to T s (replay) and wait until the page applied it
//   --seek-phase NAME:F  the same, at fraction F of the first phase of controller NAME
//   --malformed N  wait until the page shows at least N malformed messages
//   --through-restart  wait for the stack to stop (the banner) and come back (drawn again);
//                  --ready-file F is written once the page draws, before the stop is awaited
//   --screenshot   also write the whole page as PNG
//   --camera       camera position and target, base frame (m)
//   --size W,H     the page's size in CSS pixels (default 960,640)
import { mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { inflateSync } from 'node:zlib';
import { createRequire } from 'node:module';
// The project's npm packages live in tools/npm (scripts/setup: npm ci there), not at the top.
const puppeteer = createRequire(new URL('../../tools/npm/package.json', import.meta.url))('puppeteer-core');

const args = process.argv.slice(2);
const url = args[0];
const opt = (name) => { const i = args.indexOf(name); return i < 0 ? undefined : args[i + 1]; };
const timeoutMs = 1000 * Number(opt('--timeout') ?? 30);
const chromium = process.env.TORQUELAB_CHROMIUM ?? '/usr/bin/chromium';

// PNG (8-bit RGB/RGBA, non-interlaced: what chromium writes) → {w, h, px: RGBA bytes}.
function decodePng(buf) {
  let pos = 8, w = 0, h = 0, type = 0; const idat = [];
  while (pos < buf.length) {
    const len = buf.readUInt32BE(pos), kind = buf.toString('ascii', pos + 4, pos + 8), data = buf.subarray(pos + 8, pos + 8 + len);
    if (kind === 'IHDR') {
      w = data.readUInt32BE(0); h = data.readUInt32BE(4); type = data[9];
      if (data[8] !== 8 || data[12] !== 0 || (type !== 2 && type !== 6)) throw new Error(`PNG: unsupported format (depth ${data[8]}, colour type ${type})`);
    } else if (kind === 'IDAT') idat.push(data);
    pos += 12 + len;
  }
  const bpp = type === 6 ? 4 : 3, stride = w * bpp, raw = inflateSync(Buffer.concat(idat));
  const out = Buffer.alloc(w * h * 4), prev = Buffer.alloc(stride), cur = Buffer.alloc(stride);
  for (let y = 0; y < h; y++) {
    const f = raw[y * (stride + 1)];
    raw.copy(cur, 0, y * (stride + 1) + 1, (y + 1) * (stride + 1));
    for (let i = 0; i < stride; i++) {
      const a = i >= bpp ? cur[i - bpp] : 0, b = prev[i], c = i >= bpp ? prev[i - bpp] : 0;
      let p = 0;
      if (f === 1) p = a; else if (f === 2) p = b; else if (f === 3) p = (a + b) >> 1;
      else if (f === 4) { const pa = Math.abs(b - c), pb = Math.abs(a - c), pc = Math.abs(a + b - 2 * c); p = pa <= pb && pa <= pc ? a : pb <= pc ? b : c; }
      cur[i] = (cur[i] + p) & 255;
    }
    for (let x = 0; x < w; x++) for (let k = 0; k < 4; k++) out[(y * w + x) * 4 + k] = k < bpp ? cur[x * bpp + k] : 255;
    cur.copy(prev);
  }
  return { w, h, px: out };
}

async function waitFor(page, fn, arg, what) {
  try {
    await page.waitForFunction(fn, { timeout: timeoutMs, polling: 50 }, arg);
  } catch (e) {
    const last = await page.evaluate(() => window.torquelabViewer && { applied: window.torquelabViewer.applied(), frame: window.torquelabViewer.lastFrame() }).catch(() => null);
    throw new Error(`timed out waiting for ${what}; page state: ${JSON.stringify(last)?.slice(0, 2000)}`);
  }
}

const profile = mkdtempSync(join(tmpdir(), 'torquelab-viewer-chromium-'));
const browser = await puppeteer.launch({
  executablePath: chromium,
  headless: true,
  userDataDir: profile,
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync',
    '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--window-size=960,640'],
});
const result = {};
try {
  const page = await browser.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  const external = [];
  page.on('request', (r) => { if (!r.url().startsWith(new URL(url).origin)) external.push(r.url()); });
  const [vw, vh] = (opt('--size') ?? '960,640').split(',').map(Number);
  await page.setViewport({ width: vw, height: vh });
  await page.goto(url, { waitUntil: 'load', timeout: timeoutMs });
  await waitFor(page, () => window.torquelabViewer && window.torquelabViewer.ready(), null, 'the robot to be drawn');
  const cam = opt('--camera');
  if (cam) { const c = cam.split(',').map(Number); await page.evaluate((c) => window.torquelabViewer.setCamera(c.slice(0, 3), c.slice(3)), c); }
  if (args.includes('--through-restart')) {
    // The same page while the stack goes away and comes back: first the "no state" banner, then
    // a restarted HAL's states drawn again.
    await waitFor(page, () => { const f = window.torquelabViewer.lastFrame(); return f && !f.no_state; }, null, 'joint states');
    result.restarts_before = await page.evaluate(() => window.torquelabViewer.lastFrame().hal.restarts);
    if (opt('--ready-file')) writeFileSync(opt('--ready-file'), 'ready\n');
    await waitFor(page, () => window.torquelabViewer.lastFrame().no_state, null, 'the stack to stop');
    await new Promise((r) => setTimeout(r, 300));
    result.gap_banner = await page.evaluate(() => document.getElementById('banner').innerText);
    await waitFor(page, (n) => { const f = window.torquelabViewer.lastFrame(); return !f.no_state && f.hal && f.hal.restarts > n; },
      result.restarts_before, 'the restarted stack');
    await new Promise((r) => setTimeout(r, 300));
  }
  if (opt('--seq') !== undefined) {
    await waitFor(page, (s) => String(window.torquelabViewer.applied().seq) === s, opt('--seq'), `joint state seq ${opt('--seq')}`);
  }
  let seek = opt('--seek');
  if (opt('--seek-phase') !== undefined) {  // NAME:FRACTION, e.g. hybrid_force_position:0.5
    const [name, frac] = opt('--seek-phase').split(':');
    await waitFor(page, () => !!window.torquelabViewer.timeline(), null, 'the timeline');
    const p = (await page.evaluate(() => window.torquelabViewer.timeline())).phases.find((x) => x.controller === name);
    if (!p) throw new Error(`no phase '${name}' in the recording`);
    seek = String(Math.round(1000 * (p.t0 + Number(frac ?? 0.5) * (p.t1 - p.t0))) / 1000);
  }
  if (seek !== undefined) {
    const t = Number(seek);
    await page.evaluate((t) => {  // as a person drags the slider: set it, fire `input`
      const s = document.getElementById('slider'); s.value = String(t); s.dispatchEvent(new Event('input'));
      s.dispatchEvent(new Event('change'));
    }, t);
    await waitFor(page, (t) => { const a = window.torquelabViewer.applied(), f = window.torquelabViewer.lastFrame();
      return f && f.replay && !f.replay.playing && Math.abs(f.replay.t - t) < 1e-9 && a.replay_t === f.replay.t; }, t, `the slider at ${t} s`);
    // The slider's step (1 ms) may round the value; the server's play head is what was sent.
    result.slider_value = await page.evaluate(() => Number(document.getElementById('slider').value));
  }
  if (opt('--malformed') !== undefined) {
    const n = Number(opt('--malformed'));
    await waitFor(page, (n) => window.torquelabViewer.lastFrame().input.malformed_total >= n, n, `${n} malformed messages shown`);
    const before = await page.evaluate(() => window.torquelabViewer.applied().frames);
    await new Promise((r) => setTimeout(r, 1000));
    result.frames_in_1s_after_malformed = (await page.evaluate(() => window.torquelabViewer.applied().frames)) - before;
  }
  await new Promise((r) => setTimeout(r, 200));
  Object.assign(result, await page.evaluate(() => {
    const v = window.torquelabViewer;
    return { applied: v.applied(), tip_base: v.tipBase(), frame: v.lastFrame(), timeline: v.timeline(),
      arrow_visible: v.arrowVisible(), contact_visible: v.contactVisible(), box: v.armScreenBox(),
      panel: document.getElementById('panel').innerText, banner: document.getElementById('banner').innerText };
  }));
  if (opt('--screenshot')) writeFileSync(opt('--screenshot'), await page.screenshot({ type: 'png' }));
  // The arm is drawn: pixels in its screen box differ from the same scene without it (the text
  // overlays, which change by themselves, hidden in both).
  await page.evaluate(() => { for (const id of ['panel', 'banner', 'replay']) document.getElementById(id).style.visibility = 'hidden'; });
  const withArm = decodePng(Buffer.from(await page.screenshot({ type: 'png' })));
  await page.evaluate(() => window.torquelabViewer.setArmVisible(false));
  const without = decodePng(Buffer.from(await page.screenshot({ type: 'png' })));
  await page.evaluate(() => window.torquelabViewer.setArmVisible(true));
  const [x0, y0, x1, y1] = result.box.map((v) => Math.round(v));
  let inBox = 0, changed = 0, changedOutside = 0;
  for (let y = 0; y < withArm.h; y++) for (let x = 0; x < withArm.w; x++) {
    const i = (y * withArm.w + x) * 4;
    const d = Math.abs(withArm.px[i] - without.px[i]) + Math.abs(withArm.px[i + 1] - without.px[i + 1]) + Math.abs(withArm.px[i + 2] - without.px[i + 2]);
    const inside = x >= x0 && x <= x1 && y >= y0 && y <= y1;
    if (inside) { inBox++; if (d > 30) changed++; } else if (d > 30) changedOutside++;
  }
  result.pixels = { in_box: inBox, changed_in_box: changed, changed_outside: changedOutside, width: withArm.w, height: withArm.h };
  result.errors = errors;
  result.external_requests = external;
} finally {
  await browser.close();
  rmSync(profile, { recursive: true, force: true });
}
process.stdout.write(JSON.stringify(result) + '\n');
