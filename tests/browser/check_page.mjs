// The web front-end (clients/web) in a real browser: Debian's Chromium driven by
// playwright-core, against halfwayd on an ephemeral port serving the page. Usage:
//   node tests/browser/check_page.mjs HALFWAYD
// Fails (exit 1, naming what is missing) when Chromium or playwright-core is absent: CI must
// never pass by skipping. Screenshots of the page go to out/browser/.
// HALFWAY_CHROMIUM overrides /usr/bin/chromium.

import { spawn } from "node:child_process";
import { existsSync, mkdirSync, readFileSync, readdirSync } from "node:fs";
import { createRequire } from "node:module";
import path from "node:path";
import { fileURLToPath } from "node:url";

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, "..", "..");
const outDir = path.join(root, "out", "browser");
const chromiumPath = process.env.HALFWAY_CHROMIUM || "/usr/bin/chromium";
const started = Date.now();

let passed = 0;
let failed = 0;
function check(condition, what, extra) {
  if (condition) passed += 1;
  else {
    failed += 1;
    console.log(`FAIL: ${what}${extra !== undefined ? ` (${typeof extra === "string" ? extra : JSON.stringify(extra)})` : ""}`);
  }
  return condition;
}

function fatal(message) {
  console.log(`FAIL: ${message}`);
  process.exit(1);
}

if (process.argv.length !== 3) fatal("usage: node check_page.mjs HALFWAYD");
const halfwayd = process.argv[2];
if (!existsSync(chromiumPath)) {
  fatal(`no Chromium at ${chromiumPath}: install Debian's chromium (run.sh lists it) or set HALFWAY_CHROMIUM`);
}
let chromium;
try {
  ({ chromium } = createRequire(path.join(here, "package.json"))("playwright-core"));
} catch (error) {
  fatal(`playwright-core is not installed: run 'npm ci --prefix tests/browser' (run.sh test does) [${error.message}]`);
}

// halfwayd on port 0, serving the page; resolves to its base URL.
function startDaemon() {
  const daemon = spawn(halfwayd, ["--port", "0", "--workers=1", "--static", path.join(root, "clients", "web")], {
    stdio: ["ignore", "pipe", "pipe"],
  });
  let log = "";
  daemon.stderr.on("data", (chunk) => {
    log = (log + chunk).slice(-20000);
  });
  const url = new Promise((resolve, reject) => {
    let first = "";
    const timer = setTimeout(() => reject(new Error("halfwayd did not announce itself in 60 s\n" + log)), 60000);
    daemon.stdout.on("data", (chunk) => {
      first += chunk;
      const match = /^listening on (http:\/\/127\.0\.0\.1:\d+)\n/.exec(first);
      if (match) {
        clearTimeout(timer);
        resolve(match[1]);
      }
    });
    daemon.on("exit", (code) => reject(new Error(`halfwayd exited (${code})\n${log}`)));
  });
  return { daemon, url, log: () => log };
}

async function renderDirect(base, text) {
  const answer = await fetch(base + "/v1/render", {
    method: "POST",
    headers: { "Content-Type": "application/json", Accept: "image/png" },
    body: text,
  });
  return { status: answer.status, bytes: Buffer.from(await answer.arrayBuffer()) };
}

// The frame the page shows, as the bytes of its image (a blob: URL).
async function shownBytes(page) {
  const base64 = await page.evaluate(async () => {
    const answer = await fetch(document.getElementById("frame").src);
    const bytes = new Uint8Array(await answer.arrayBuffer());
    let binary = "";
    for (let i = 0; i < bytes.length; i += 0x8000) binary += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
    return btoa(binary);
  });
  return Buffer.from(base64, "base64");
}

// Mean RGB, 0..255, of the shown frame's pixels that are not background (any channel > 8).
async function meanLitColour(page) {
  return page.evaluate(async () => {
    const image = document.getElementById("frame");
    await image.decode();
    const canvas = new OffscreenCanvas(image.naturalWidth, image.naturalHeight);
    const context = canvas.getContext("2d");
    context.drawImage(image, 0, 0);
    const { data } = context.getImageData(0, 0, canvas.width, canvas.height);
    const sum = [0, 0, 0];
    let count = 0;
    for (let i = 0; i < data.length; i += 4) {
      if (data[i] > 8 || data[i + 1] > 8 || data[i + 2] > 8) {
        sum[0] += data[i];
        sum[1] += data[i + 1];
        sum[2] += data[i + 2];
        count += 1;
      }
    }
    return { rgb: sum.map((s) => s / Math.max(count, 1)), count };
  });
}

const frames = (page) => page.evaluate(() => Number(document.body.dataset.frames));

// Waits for a frame after `since` frames with nothing pending.
async function settled(page, since = 0) {
  await page.waitForFunction(
    (n) => Number(document.body.dataset.frames) > n && document.body.dataset.render === "idle",
    since,
    { timeout: 30000 },
  );
}

const sceneOf = async (page) => JSON.parse(await page.inputValue("#json"));
const control = (pointer) => `[data-pointer="${pointer}"]`;

async function main() {
  mkdirSync(outDir, { recursive: true });
  const { daemon, url, log } = startDaemon();
  let browser;
  try {
    const base = await url;
    browser = await chromium.launch({
      executablePath: chromiumPath,
      headless: true,
      args: process.getuid && process.getuid() === 0 ? ["--no-sandbox"] : [],
    });
    const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
    const page = await context.newPage();
    const pageErrors = [];
    page.on("pageerror", (error) => pageErrors.push(String(error)));
    let aborted = 0;
    page.on("requestfailed", (request) => {
      if (request.url().endsWith("/v1/render")) aborted += 1;
    });

    // 1. The default frame.
    await page.goto(base + "/");
    await settled(page);
    const defaultScene = await (await fetch(base + "/v1/default-scene.json")).json();
    check(JSON.stringify(await sceneOf(page)) === JSON.stringify(defaultScene), "the page starts with the default scene");
    const direct = await renderDirect(base, JSON.stringify(defaultScene));
    check(direct.status === 200 && (await shownBytes(page)).equals(direct.bytes), "the default frame is the daemon's render of the default scene");
    check(await page.evaluate(() => document.getElementById("frame").naturalWidth === 512), "the frame is 512 wide");
    const errorText = await page.textContent("#stat-error");
    check(/^max [\d.e+-]+, RMS [\d.e+-]+/.test(errorText), "the predicted shading error is shown", errorText);
    check(/ms$/.test(await page.textContent("#stat-render")), "Server-Timing render is shown", await page.textContent("#stat-render"));
    const cacheText = await page.textContent("#stat-cache");
    check(/^(miss|hit|joined)/.test(cacheText), "Halfway-Cache is shown", cacheText);

    // Every control labelled.
    const unlabelled = await page.evaluate(() =>
      [...document.querySelectorAll("input, select, textarea, button")]
        .filter((e) => !e.hidden && !(e.labels && e.labels.length) && !e.getAttribute("aria-label") && !e.getAttribute("aria-labelledby") && !(e.tagName === "BUTTON" && e.textContent.trim()))
        .map((e) => e.outerHTML.slice(0, 80)),
    );
    check(unlabelled.length === 0, "every control has a label", unlabelled);

    // 2. The light's diffuse colour from red to green: the lit pixels turn green.
    const before = await meanLitColour(page);
    let n = await frames(page);
    await page.fill(control("/lights/0/diffuse"), "#00ff00");
    await settled(page, n);
    const after = await meanLitColour(page);
    const diffuse = (await sceneOf(page)).lights[0].diffuse;
    check(JSON.stringify(diffuse) === JSON.stringify([0, 1, 0, 1]), "the JSON follows the colour control", diffuse);
    check(after.rgb[1] > before.rgb[1] + 30, "green diffuse light: the lit pixels' green rises", { before: before.rgb, after: after.rgb });
    check(after.rgb[0] < before.rgb[0] - 10, "no red diffuse light any more: their red falls", { before: before.rgb, after: after.rgb });

    // 3. Drag to orbit: the camera's eye moves about its target, at the same distance.
    const eyeBefore = (await sceneOf(page)).camera.eye;
    const box = await page.locator("#stage").boundingBox();
    n = await frames(page);
    await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
    await page.mouse.down();
    for (let step = 1; step <= 10; step += 1) await page.mouse.move(box.x + box.width / 2 + step * 12, box.y + box.height / 2 + step * 3);
    await page.mouse.up();
    await settled(page, n);
    const eyeAfter = (await sceneOf(page)).camera.eye;
    const distance = (v) => Math.hypot(...v);
    check(Math.abs(eyeAfter[0] - eyeBefore[0]) > 0.5, "dragging orbits: the eye in the JSON moved", { eyeBefore, eyeAfter });
    check(Math.abs(distance(eyeAfter) - distance(eyeBefore)) < 1e-3, "orbiting keeps the distance to the target", { eyeBefore, eyeAfter });
    check(Number(await page.inputValue(control("/camera/eye/0"))) === eyeAfter[0], "the eye x control follows the orbit");
    const orbited = await shownBytes(page);
    check(orbited.equals((await renderDirect(base, JSON.stringify(await sceneOf(page)))).bytes), "the orbited frame is the render of the orbited scene");

    // Shift-drag moves the selected light about the target, the camera stays.
    const lightBefore = (await sceneOf(page)).lights[0].position;
    n = await frames(page);
    await page.keyboard.down("Shift");
    await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
    await page.mouse.down();
    for (let step = 1; step <= 5; step += 1) await page.mouse.move(box.x + box.width / 2 - step * 15, box.y + box.height / 2);
    await page.mouse.up();
    await page.keyboard.up("Shift");
    await settled(page, n);
    const moved = await sceneOf(page);
    check(JSON.stringify(moved.lights[0].position) !== JSON.stringify(lightBefore) && Math.abs(distance(moved.lights[0].position.slice(0, 3)) - distance(lightBefore.slice(0, 3))) < 1e-3,
      "Shift-drag orbits the selected light", { lightBefore, after: moved.lights[0].position });
    check(JSON.stringify(moved.camera.eye) === JSON.stringify(eyeAfter), "Shift-drag leaves the camera", moved.camera.eye);

    // The keyboard does it too.
    n = await frames(page);
    await page.focus("#stage");
    await page.keyboard.press("ArrowLeft");
    await settled(page, n);
    check(JSON.stringify((await sceneOf(page)).camera.eye) !== JSON.stringify(eyeAfter), "the arrow keys orbit");

    // 4. An invalid value: the problem is shown at its control and in the JSON text.
    n = await frames(page);
    await page.fill(control("/objects/0/mesh/sphere/radius"), "-2");
    await page.waitForSelector("#problems:not([hidden])", { timeout: 30000 });
    const invalid = await page.getAttribute(control("/objects/0/mesh/sphere/radius"), "aria-invalid");
    check(invalid === "true", "the radius control is marked invalid", invalid);
    const message = await page.evaluate(
      (selector) => document.querySelector(selector).closest(".row").querySelector(".control-error")?.textContent ?? "",
      control("/objects/0/mesh/sphere/radius"),
    );
    check(/radius/.test(message) && /> 0/.test(message), "the problem's detail is shown beside its control", message);
    const marked = await page.$$eval("#json-backdrop mark", (marks) => marks.map((m) => m.textContent));
    check(marked.some((text) => /"radius": -2/.test(text)), "the JSON text the pointer names is highlighted", marked);
    const listed = await page.textContent("#problems");
    check(listed.includes("/objects/0/mesh/sphere/radius"), "the problem list names the pointer", listed);
    await page.screenshot({ path: path.join(outDir, "invalid-value.png") });
    n = await frames(page);
    await page.fill(control("/objects/0/mesh/sphere/radius"), "1");
    await settled(page, n);
    check((await page.getAttribute(control("/objects/0/mesh/sphere/radius"), "aria-invalid")) === null && (await page.isHidden("#problems")), "a valid value clears the problem");

    // The JSON view edits the controls.
    n = await frames(page);
    const edited = await sceneOf(page);
    edited.lights[0].specular = [0, 0, 1, 1];
    await page.fill("#json", JSON.stringify(edited, null, 2));
    await settled(page, n);
    check((await page.inputValue(control("/lights/0/specular"))) === "#0000ff", "editing the JSON moves the controls");

    // Download as EXR: the current scene rendered with Accept: image/x-exr.
    await page.selectOption("#format", "image/x-exr");
    const [download] = await Promise.all([page.waitForEvent("download", { timeout: 30000 }), page.click("#download")]);
    const exrPath = path.join(outDir, "download.exr");
    await download.saveAs(exrPath);
    const exr = (await import("node:fs")).readFileSync(exrPath);
    check(download.suggestedFilename() === "halfway.exr" && exr.readUInt32LE(0) === 20000630, "Download as EXR gives an OpenEXR file", download.suggestedFilename());
    await page.selectOption("#format", "image/png");

    // 5. Fast changes in a row (heavier frames, so renders are in flight when the next is
    // sent): the last frame shown is the render of the last scene.
    await page.fill(control("/image/width"), "1024");
    await page.fill(control("/image/height"), "1024");
    await page.fill(`input[type="number"]${control("/objects/0/mesh/sphere/slices")}`, "512");
    await page.fill(control("/objects/0/mesh/sphere/stacks"), "256");
    n = await frames(page);
    for (const [k, x] of [0.5, -1, 2, -2.5, 1.5, 3, -0.75].entries()) {
      await page.fill(control("/lights/0/position/0"), String(x));
      await page.waitForTimeout(k % 2 ? 10 : 200);
    }
    await settled(page, n);
    // A stale answer arriving late must not replace the last frame either.
    await page.waitForTimeout(800);
    const last = await sceneOf(page);
    check(last.lights[0].position[0] === -0.75, "the JSON holds the last value typed", last.lights[0].position);
    const lastDirect = await renderDirect(base, JSON.stringify(last));
    check(lastDirect.status === 200 && (await shownBytes(page)).equals(lastDirect.bytes), "after fast changes the frame shown is the last scene's");
    console.log(`fast changes: ${await frames(page) - n} frames shown, ${aborted} requests cancelled`);
    await page.screenshot({ path: path.join(outDir, "page-1280x800.png") });

    // 6. The shareable link restores the scene (and so the frame).
    await page.click("#share");
    const link = await page.inputValue("#share-link");
    check(link.startsWith(base + "/#scene="), "the share link carries the scene in its fragment", link.slice(0, 80));
    const shownLast = await shownBytes(page);
    const second = await context.newPage();
    second.on("pageerror", (error) => pageErrors.push(String(error)));
    await second.goto(link);
    await settled(second);
    check(JSON.stringify(await sceneOf(second)) === JSON.stringify(last), "the link restores the scene");
    check((await shownBytes(second)).equals(shownLast), "the link's page shows the same frame");

    // 7. The examples picker offers the gallery's scenes (examples/*.json); picking one shows
    // that scene and its render.
    const galleryFiles = readdirSync(path.join(root, "examples")).filter((file) => file.endsWith(".json")).sort();
    const options = await page.$$eval("#examples option", (all) => all.map((option) => option.textContent));
    check(options.length === 1 + galleryFiles.length, "the picker offers the default scene and every gallery scene", options);
    const primitives = JSON.parse(readFileSync(path.join(root, "examples", "13_primitives.json"), "utf8"));
    n = await frames(page);
    await page.selectOption("#examples", { label: "Every primitive" });
    await settled(page, n);
    check(JSON.stringify(await sceneOf(page)) === JSON.stringify(primitives), "picking a gallery example loads its scene");
    const primitivesDirect = await renderDirect(base, JSON.stringify(primitives));
    check(primitivesDirect.status === 200 && (await shownBytes(page)).equals(primitivesDirect.bytes), "and shows its render");

    // Narrow window: nothing wider than the window.
    await second.setViewportSize({ width: 420, height: 900 });
    const overflow = await second.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    check(overflow <= 1, "a 420 px window needs no horizontal scrolling", overflow);
    await second.screenshot({ path: path.join(outDir, "page-narrow.png"), fullPage: true });

    check(pageErrors.length === 0, "no uncaught errors on the page", pageErrors);
  } finally {
    if (browser) await browser.close();
    daemon.kill("SIGTERM");
    if (failed) console.log("--- halfwayd stderr (end) ---\n" + log().slice(-3000));
  }
}

main()
  .catch((error) => {
    failed += 1;
    console.log("FAIL: " + (error.stack || error));
  })
  .finally(() => {
    console.log(`browser: ${passed} passed, ${failed} failed (${((Date.now() - started) / 1000).toFixed(1)} s); screenshots in ${outDir}`);
    process.exit(failed ? 1 : 0);
  });
