// Drives the web demo (built by `bash web/build` into target/web/) in headless Chromium
// through the DevTools protocol, once per backend, and checks:
//   - the page loads with no console errors and no uncaught exceptions;
//   - it reports the backend it was asked for (WebGL2 → "Gl", WebGPU → "BrowserWebGpu");
//   - two screenshots a second apart show liquid (coverage above a threshold) and differ;
//   - after N fixed 1/60 s frames its state hash equals the native one (argument 1);
//   - the renderer's golden scene, drawn by the page, is within the render tests'
//     tolerance of tests/golden/dam_break.png;
// and, as "none", in a browser with WebGL and WebGPU switched off (--disable-3d-apis),
// that the page says on the page, in words, that it needs one of them.
//
//   node --experimental-websocket web/test.mjs <native hash> [frames] [particles] [backends]
//
// Uses only Node's standard library (Node ≥ 20; WebSocket behind the flag before 22) and
// Debian's `chromium` (headless, SwiftShader: software rendering, so the FPS compare only
// backends with each other). Writes the screenshots to target/web-test/.
import { spawn } from "node:child_process";
import { createServer } from "node:http";
import { readFile, mkdir, writeFile, mkdtemp, rm } from "node:fs/promises";
import { extname, join, normalize } from "node:path";
import { tmpdir } from "node:os";
import { inflateSync } from "node:zlib";

const [expectedHash, framesArg, particlesArg, backendsArg] = process.argv.slice(2);
if (!/^0x[0-9a-f]{16}$/.test(expectedHash ?? "")) {
  console.error("usage: node --experimental-websocket web/test.mjs 0x<native hash> [frames] [particles] [webgl2,webgpu]");
  process.exit(2);
}
const FRAMES = Number(framesArg ?? 120);
const PARTICLES = Number(particlesArg ?? 3000);
const BACKENDS = (backendsArg ?? "webgl2,webgpu,none").split(",");
const ROOT = "target/web";
const OUT = "target/web-test";
const CHROMIUM = process.env.CHROMIUM ?? "chromium";
/** Fraction of the screenshot that must be liquid. */
const MIN_COVERAGE = 0.03;
/** Fraction of pixels that must change in a second. */
const MIN_CHANGE = 0.005;
const TIMEOUT_MS = Number(process.env.SPH2D_WEB_TIMEOUT_MS ?? 240000);

const MIME = {
  ".html": "text/html",
  ".js": "text/javascript",
  ".wasm": "application/wasm",
  ".png": "image/png",
};

function serve() {
  const server = createServer(async (req, res) => {
    const path = normalize(decodeURIComponent(new URL(req.url, "http://x").pathname));
    const file = join(ROOT, path === "/" ? "index.html" : path);
    try {
      const body = await readFile(file);
      res.writeHead(200, { "content-type": MIME[extname(file)] ?? "application/octet-stream" });
      res.end(body);
    } catch {
      res.writeHead(404);
      res.end();
    }
  });
  return new Promise((ok) => server.listen(0, "127.0.0.1", () => ok(server)));
}

/** A minimal DevTools protocol client over the browser's WebSocket. */
class Cdp {
  constructor(url) {
    this.ws = new WebSocket(url);
    this.next = 1;
    this.pending = new Map();
    this.listeners = [];
    this.ws.onmessage = (m) => {
      const msg = JSON.parse(m.data);
      if (msg.id && this.pending.has(msg.id)) {
        const { ok, fail } = this.pending.get(msg.id);
        this.pending.delete(msg.id);
        msg.error ? fail(new Error(`${msg.error.message} ${msg.error.data ?? ""}`)) : ok(msg.result);
      } else if (msg.method) {
        for (const l of this.listeners) l(msg);
      }
    };
  }
  open() {
    return new Promise((ok, fail) => {
      this.ws.onopen = ok;
      this.ws.onerror = fail;
    });
  }
  send(method, params = {}, sessionId) {
    const id = this.next++;
    this.ws.send(JSON.stringify({ id, method, params, sessionId }));
    return new Promise((ok, fail) => this.pending.set(id, { ok, fail }));
  }
  on(f) {
    this.listeners.push(f);
  }
  close() {
    this.ws.close();
  }
}

function launch(backend, profile) {
  const args = [
    "--headless",
    "--no-sandbox",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--remote-debugging-port=0",
    "--remote-debugging-address=127.0.0.1",
    `--user-data-dir=${profile}`,
    "--window-size=1000,760",
    "--no-first-run",
    "--disable-gpu-sandbox",
  ];
  if (backend === "none") args.push("--disable-3d-apis");
  if (backend === "webgpu") {
    // SwiftShader's Vulkan for Dawn; without `--use-vulkan` the canvas is not composited
    // into headless screenshots.
    args.push("--enable-unsafe-webgpu", "--use-webgpu-adapter=swiftshader", "--enable-features=Vulkan", "--use-vulkan=swiftshader");
  }
  args.push(...(process.env.CHROMIUM_FLAGS ?? "").split(" ").filter(Boolean));
  args.push("about:blank");
  const child = spawn(CHROMIUM, args, { stdio: ["ignore", "ignore", "pipe"] });
  return new Promise((ok, fail) => {
    let err = "";
    child.stderr.on("data", (d) => {
      err += d;
      const m = /DevTools listening on (ws:\/\/\S+)/.exec(err);
      if (m) ok({ child, url: m[1] });
    });
    child.on("exit", (code) => fail(new Error(`chromium exited (${code}):\n${err}`)));
  });
}

/** Decodes an 8-bit RGB or RGBA PNG (what Chromium's screenshots are) into RGBA. */
function decodePng(buf) {
  let pos = 8;
  let width = 0, height = 0, type = 0;
  const idat = [];
  while (pos < buf.length) {
    const len = buf.readUInt32BE(pos);
    const kind = buf.toString("latin1", pos + 4, pos + 8);
    const data = buf.subarray(pos + 8, pos + 8 + len);
    if (kind === "IHDR") {
      width = data.readUInt32BE(0);
      height = data.readUInt32BE(4);
      if (data[8] !== 8 || data[12] !== 0) throw new Error("unsupported PNG");
      type = data[9];
    } else if (kind === "IDAT") {
      idat.push(data);
    }
    pos += 12 + len;
  }
  const bpp = type === 6 ? 4 : type === 2 ? 3 : 0;
  if (!bpp) throw new Error(`unsupported PNG colour type ${type}`);
  const raw = inflateSync(Buffer.concat(idat));
  const stride = width * bpp;
  const px = Buffer.alloc(stride * height);
  for (let y = 0; y < height; y++) {
    const f = raw[y * (stride + 1)];
    const src = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    const row = px.subarray(y * stride, (y + 1) * stride);
    const up = y > 0 ? px.subarray((y - 1) * stride, y * stride) : Buffer.alloc(stride);
    for (let x = 0; x < stride; x++) {
      const a = x >= bpp ? row[x - bpp] : 0, b = up[x], c = x >= bpp ? up[x - bpp] : 0;
      let v = src[x];
      if (f === 1) v += a;
      else if (f === 2) v += b;
      else if (f === 3) v += (a + b) >> 1;
      else if (f === 4) {
        const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
        v += pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      }
      row[x] = v & 255;
    }
  }
  const rgba = Buffer.alloc(width * height * 4);
  for (let i = 0; i < width * height; i++) {
    for (let c = 0; c < 3; c++) rgba[i * 4 + c] = px[i * bpp + c];
    rgba[i * 4 + 3] = bpp === 4 ? px[i * bpp + 3] : 255;
  }
  return { width, height, rgba };
}

/** Liquid pixels: the demo's blue-to-white speed colours, not the dark background, the
 * brown bodies or the grey text. */
function coverage({ rgba }) {
  let n = 0;
  for (let i = 0; i < rgba.length; i += 4) {
    const [r, g, b] = [rgba[i], rgba[i + 1], rgba[i + 2]];
    if (b >= 120 && b > r + 40 && g > r) n++;
  }
  return n / (rgba.length / 4);
}

function changed(a, b) {
  let n = 0;
  for (let i = 0; i < a.rgba.length; i += 4) {
    const d = Math.abs(a.rgba[i] - b.rgba[i]) + Math.abs(a.rgba[i + 1] - b.rgba[i + 1]) + Math.abs(a.rgba[i + 2] - b.rgba[i + 2]);
    if (d > 24) n++;
  }
  return n / (a.rgba.length / 4);
}

const sleep = (ms) => new Promise((ok) => setTimeout(ok, ms));

// As in examples/shared/golden.rs (the native render tests use the same).
const GOLDEN = "tests/golden/dam_break.png";
const PIXEL_TOLERANCE = 24;
const MAX_DIFFERING = 0.005;

/** The renderer's golden scene drawn by the page on `backend`, against the golden image:
 * the fraction of pixels that differ by more than the tolerance. */
async function goldenCheck(send, port, backend) {
  await send("Page.navigate", { url: `http://127.0.0.1:${port}/?golden=1` });
  const expression = `(async () => {
    for (let i = 0; i < 400 && !window.sph2dGolden; i++) await new Promise((ok) => setTimeout(ok, 50));
    const px = await window.sph2dGolden(${JSON.stringify(backend)});
    let s = "";
    for (let i = 0; i < px.length; i += 8192) s += String.fromCharCode(...px.subarray(i, i + 8192));
    return btoa(s);
  })()`;
  const r = await send("Runtime.evaluate", { expression, awaitPromise: true, returnByValue: true });
  if (r.exceptionDetails) throw new Error(`golden: ${r.exceptionDetails.exception?.description ?? r.exceptionDetails.text}`);
  const actual = Buffer.from(r.result.value, "base64");
  const golden = decodePng(await readFile(GOLDEN));
  if (actual.length !== golden.rgba.length) throw new Error(`golden: ${actual.length} bytes, expected ${golden.rgba.length}`);
  let differ = 0;
  for (let i = 0; i < actual.length; i += 4) {
    let d = 0;
    for (let c = 0; c < 4; c++) d = Math.max(d, Math.abs(actual[i + c] - golden.rgba[i + c]));
    if (d > PIXEL_TOLERANCE) differ++;
  }
  return differ / (actual.length / 4);
}

async function runBackend(backend, port) {
  const profile = await mkdtemp(join(tmpdir(), "sph2d-chromium-"));
  const { child, url } = await launch(backend, profile);
  const cdp = new Cdp(url);
  const problems = [];
  try {
    await cdp.open();
    const { targetId } = await cdp.send("Target.createTarget", { url: "about:blank" });
    const { sessionId } = await cdp.send("Target.attachToTarget", { targetId, flatten: true });
    const send = (m, p) => cdp.send(m, p, sessionId);
    cdp.on((msg) => {
      if (msg.sessionId !== sessionId) return;
      if (msg.method === "Runtime.consoleAPICalled" && msg.params.type === "error") {
        problems.push(`console.error: ${msg.params.args.map((a) => a.value ?? a.description).join(" ")}`);
      } else if (msg.method === "Runtime.exceptionThrown") {
        const d = msg.params.exceptionDetails;
        problems.push(`exception: ${d.exception?.description ?? d.text}`);
      } else if (msg.method === "Log.entryAdded" && msg.params.entry.level === "error") {
        problems.push(`log: ${msg.params.entry.text}`);
      }
    });
    await send("Runtime.enable");
    await send("Log.enable");
    await send("Page.enable");
    await send("Emulation.setDeviceMetricsOverride", { width: 1000, height: 760, deviceScaleFactor: 1, mobile: false });
    if (backend === "none") {
      // No GPU API at all: the page must say so, on the page.
      await send("Page.navigate", { url: `http://127.0.0.1:${port}/` });
      const start = Date.now();
      for (;;) {
        const r = await send("Runtime.evaluate", {
          expression: "(() => { const e = document.getElementById('message'); return e ? JSON.stringify({ cls: e.className, text: e.textContent, status: window.sph2dStatus ? window.sph2dStatus() : null }) : 'null'; })()",
          returnByValue: true,
        });
        const m = typeof r.result?.value === "string" ? JSON.parse(r.result.value) : null;
        if (m?.status?.error) {
          if (m.cls !== "error" || !m.text.includes("needs WebGPU or WebGL2")) throw new Error(`no clear message on the page: ${JSON.stringify(m)}`);
          if (m.status.backend) throw new Error(`a backend came up: ${m.status.backend}`);
          return { backend, message: m.text.slice(0, 120) };
        }
        if (Date.now() - start > 60000) throw new Error(`no error after 60 s: ${JSON.stringify(m)}`);
        await sleep(250);
      }
    }
    const page = `http://127.0.0.1:${port}/?backend=${backend}&fixed=1&hash_at=${FRAMES}&particles=${PARTICLES}`;
    await send("Page.navigate", { url: page });
    const status = async () => {
      const r = await send("Runtime.evaluate", { expression: "window.sph2dStatus ? JSON.stringify(window.sph2dStatus()) : null", returnByValue: true });
      return r.result.value ? JSON.parse(r.result.value) : null;
    };
    const start = Date.now();
    let s = null;
    for (;;) {
      s = await status();
      if (s?.error) throw new Error(`the page stopped: ${s.error}`);
      if (problems.length) throw new Error(problems.join("\n"));
      if (s?.hash_at) break;
      if (Date.now() - start > TIMEOUT_MS) {
        const { data } = await send("Page.captureScreenshot", { format: "png" });
        await writeFile(join(OUT, `${backend}-timeout.png`), Buffer.from(data, "base64"));
        throw new Error(`no hash after ${TIMEOUT_MS} ms: ${JSON.stringify(s)}`);
      }
      await sleep(250);
    }
    const loadSeconds = (Date.now() - start) / 1000;
    const shot = async (name) => {
      const { data } = await send("Page.captureScreenshot", { format: "png" });
      const buf = Buffer.from(data, "base64");
      await writeFile(join(OUT, `${backend}-${name}.png`), buf);
      return decodePng(buf);
    };
    const a = await shot("a");
    const sa = await status();
    await sleep(1000);
    const b = await shot("b");
    const sb = await status();
    const fps = (sb.frames - sa.frames) / 1.0;
    const result = {
      backend,
      got: s.backend,
      adapter: s.adapter,
      hash: s.hash_at,
      coverage: [coverage(a), coverage(b)],
      change: changed(a, b),
      fps_page: sb.fps,
      frames_per_s_measured: fps,
      step_ms: sb.step_ms,
      particles: sb.particles,
      seconds_to_frame_n: loadSeconds,
    };
    result.golden_differing = await Promise.race([
      goldenCheck(send, port, backend),
      sleep(120000).then(() => { throw new Error("golden: no image after 120 s"); }),
    ]);
    if (result.golden_differing > MAX_DIFFERING) problems.push(`golden image: ${result.golden_differing} of the pixels differ by more than ${PIXEL_TOLERANCE}`);
    const want = backend === "webgpu" ? "BrowserWebGpu" : "Gl";
    if (s.backend !== want) problems.push(`asked for ${backend}, got backend ${s.backend}`);
    if (s.hash_at !== expectedHash) problems.push(`state hash after ${FRAMES} frames ${s.hash_at}, native ${expectedHash}`);
    if (Math.min(...result.coverage) < MIN_COVERAGE) problems.push(`liquid coverage ${result.coverage} below ${MIN_COVERAGE}`);
    if (result.change < MIN_CHANGE) problems.push(`only ${result.change} of the pixels changed in a second`);
    if (problems.length) throw new Error(problems.join("\n"));
    return result;
  } finally {
    cdp.close();
    child.kill("SIGKILL");
    // Chromium may still be writing its profile as it dies.
    await rm(profile, { recursive: true, force: true, maxRetries: 10 }).catch(() => {});
  }
}

await mkdir(OUT, { recursive: true });
const server = await serve();
const port = server.address().port;
let failed = false;
for (const backend of BACKENDS) {
  try {
    const r = await runBackend(backend, port);
    console.log(`ok ${backend}: ${JSON.stringify(r)}`);
  } catch (e) {
    failed = true;
    console.error(`FAILED ${backend}: ${e.message}`);
  }
}
server.close();
process.exit(failed ? 1 : 0);
