// The lighting editor: the scene is one JSON document, shown as controls and as text, kept in
// sync both ways, rendered live by the daemon that serves this page (docs/web.md).

import { ControlPanel } from "./controls.js";
import { EXAMPLES } from "./examples.js";
import { locate } from "./json_locate.js";
import { LiveRenderer } from "./live_render.js";
import { dollyCamera, orbitCamera, orbitLight } from "./orbit.js";

const $ = (id) => document.getElementById(id);
const jsonText = $("json");
const backdrop = $("json-backdrop");
const jsonStatus = $("json-status");
const frame = $("frame");
const stage = $("stage");
const problems = $("problems");

let scene = {};
let frameUrl = null;
let frameBlob = null;
let frameText = null;
let selectedLight = 0;
let errorSpans = [];

const panel = new ControlPanel($("controls"), {
  getScene: () => scene,
  onEdit: ({ structural }) => {
    if (structural) panel.build();
    else panel.refresh();
    showJson();
    renderer.schedule(sceneText());
  },
  onSelectLight: (i) => {
    selectedLight = i;
  },
});

const sceneText = () => JSON.stringify(scene);

function setState(state) {
  document.body.dataset.render = state;
  $("render-state").textContent =
    { idle: "up to date", pending: "waiting for more edits…", rendering: "rendering…" }[state] ?? state;
}

// ---- the JSON view, with the text a problem names highlighted behind it ----

function escapeHtml(text) {
  return text.replace(/&/g, "&amp;").replace(/</g, "&lt;").replace(/>/g, "&gt;");
}

function paintBackdrop() {
  const text = jsonText.value;
  const spans = [...errorSpans].sort((a, b) => a.start - b.start);
  let html = "";
  let at = 0;
  for (const span of spans) {
    if (span.start < at) continue;
    html += escapeHtml(text.slice(at, span.start)) + "<mark>" + escapeHtml(text.slice(span.start, span.end)) + "</mark>";
    at = span.end;
  }
  backdrop.innerHTML = html + escapeHtml(text.slice(at)) + "\n";
  backdrop.scrollTop = jsonText.scrollTop;
}

// Indented, with arrays of numbers and strings on one line (colours, vectors, positions).
function formatScene(value) {
  return JSON.stringify(value, null, 2).replace(/\[\n\s*([^\[\]{}]*?)\n\s*\]/g, (_, items) => "[" + items.split(/,\n\s*/).join(", ") + "]");
}

function showJson() {
  jsonText.value = formatScene(scene);
  jsonText.removeAttribute("aria-invalid");
  jsonStatus.textContent = "";
  errorSpans = [];
  paintBackdrop();
}

let jsonTimer = null;
jsonText.addEventListener("input", () => {
  clearTimeout(jsonTimer);
  errorSpans = [];
  paintBackdrop();
  jsonTimer = setTimeout(() => {
    try {
      const parsed = JSON.parse(jsonText.value);
      if (parsed === null || typeof parsed !== "object" || Array.isArray(parsed)) throw new Error("a scene is a JSON object");
      scene = parsed;
      jsonText.removeAttribute("aria-invalid");
      jsonStatus.textContent = "";
      panel.build();
      renderer.schedule(jsonText.value);
    } catch (error) {
      jsonText.setAttribute("aria-invalid", "true");
      jsonStatus.textContent = "Not valid JSON yet: " + error.message;
    }
  }, 300);
});
jsonText.addEventListener("scroll", () => {
  backdrop.scrollTop = jsonText.scrollTop;
  backdrop.scrollLeft = jsonText.scrollLeft;
});

// ---- frames, timings, errors ----

function parseServerTiming(value) {
  const metrics = {};
  for (const part of (value ?? "").split(",")) {
    const [name, ...params] = part.trim().split(";");
    const duration = params.find((p) => p.trim().startsWith("dur="));
    if (name) metrics[name] = duration ? Number(duration.trim().slice(4)) : null;
  }
  return metrics;
}

function describeError(value) {
  if (!value) return "—";
  if (value === "unknown") return "unknown (no predictor for an object of this scene)";
  const max = /max=([^,\s]+)/.exec(value)?.[1];
  const rms = /rms=([^,\s]+)/.exec(value)?.[1];
  return `max ${max}, RMS ${rms} (8-bit levels)`;
}

function showFrame({ blob, headers, text, elapsedMs }) {
  const url = URL.createObjectURL(blob);
  frame.onload = () => {
    if (frameUrl && frameUrl !== url) URL.revokeObjectURL(frameUrl);
    frameUrl = url;
  };
  frame.src = url;
  frame.alt = "the rendered scene";
  frameBlob = blob;
  frameText = text;
  frame.dataset.etag = headers.get("ETag") ?? "";
  document.body.dataset.frames = String(Number(document.body.dataset.frames ?? 0) + 1);
  const timing = parseServerTiming(headers.get("Server-Timing"));
  const ms = (name) => (timing[name] === undefined || timing[name] === null ? "—" : timing[name].toFixed(1) + " ms");
  $("stat-queue").textContent = ms("queue");
  $("stat-render").textContent = ms("render");
  $("stat-encode").textContent = ms("encode");
  const shortcut = timing.cache !== undefined ? `cache ${ms("cache")}` : timing.flight !== undefined ? `joined ${ms("flight")}` : "";
  $("stat-cache").textContent = (headers.get("Halfway-Cache") ?? "—") + (shortcut ? ` (${shortcut})` : "");
  $("stat-error").textContent = describeError(headers.get("Halfway-Error"));
  $("stat-tessellation").textContent = headers.get("Halfway-Tessellation") ?? "fixed";
  $("stat-round-trip").textContent = `${elapsedMs.toFixed(0)} ms, ${(blob.size / 1024).toFixed(1)} KiB`;
  showProblems([]);
}

function showProblems(errors, summary) {
  panel.clearErrors();
  errorSpans = [];
  problems.replaceChildren();
  stage.classList.toggle("stale", Boolean(errors.length || summary));
  if (!errors.length && !summary) {
    problems.hidden = true;
    paintBackdrop();
    return;
  }
  problems.hidden = false;
  if (summary) problems.append(Object.assign(document.createElement("p"), { textContent: summary }));
  const list = document.createElement("ul");
  for (const entry of errors) {
    const item = document.createElement("li");
    const where = typeof entry.pointer === "string" ? entry.pointer || "(the scene)" : "(no pointer)";
    const button = Object.assign(document.createElement("button"), { type: "button", textContent: where, className: "pointer" });
    button.addEventListener("click", () => focusPointer(entry.pointer));
    item.append(Object.assign(document.createElement("code"), { textContent: entry.code ?? "" }), " at ", button, ": ", entry.detail ?? "");
    list.append(item);
    if (typeof entry.pointer === "string") {
      const span = locate(jsonText.value, entry.pointer);
      if (span) errorSpans.push(span);
    }
  }
  problems.append(list);
  const first = panel.showErrors(errors);
  if (first && first !== document.activeElement) first.scrollIntoView({ block: "nearest" });
  paintBackdrop();
  if (errorSpans.length) scrollJsonTo(errorSpans[0].start);
}

// The JSON view scrolled so that `offset` is in sight (without moving the caret).
function scrollJsonTo(offset) {
  const line = jsonText.value.slice(0, offset).split("\n").length - 1;
  const lineHeight = parseFloat(getComputedStyle(jsonText).lineHeight) || 16;
  const top = line * lineHeight;
  if (top < jsonText.scrollTop || top > jsonText.scrollTop + jsonText.clientHeight - 2 * lineHeight) {
    jsonText.scrollTop = Math.max(0, top - jsonText.clientHeight / 3);
  }
  backdrop.scrollTop = jsonText.scrollTop;
}

function focusPointer(pointer) {
  const [control] = panel.controlsFor(pointer ?? "");
  if (control) control.focus();
  const span = locate(jsonText.value, pointer ?? "");
  if (span) jsonText.setSelectionRange(span.start, span.end);
}

const renderer = new LiveRenderer({
  onFrame: showFrame,
  onProblem: ({ status, problem, body }) => {
    if (problem && typeof problem === "object") {
      const errors = Array.isArray(problem.errors) && problem.errors.length ? problem.errors : [problem];
      showProblems(errors, `${status} ${problem.title ?? ""}: ${problem.detail ?? ""}`);
    } else {
      showProblems([], `${status}: ${body.slice(0, 200)}`);
    }
  },
  onFailure: (error) => showProblems([], "The daemon could not be reached: " + error.message),
  onState: setState,
});

// ---- direct manipulation: orbit, dolly, move the selected light ----

function turn(yaw, pitch, moveLight) {
  const light = scene.lights?.[selectedLight];
  if (moveLight && light && Array.isArray(light.position)) {
    light.position = orbitLight(light.position, scene.camera ?? {}, yaw, pitch);
  } else {
    scene.camera = orbitCamera(scene.camera ?? {}, yaw, pitch);
  }
  panel.refresh();
  showJson();
}

let drag = null;
stage.addEventListener("pointerdown", (event) => {
  if (event.button !== 0) return;
  drag = { x: event.clientX, y: event.clientY };
  stage.setPointerCapture(event.pointerId);
  stage.focus();
  event.preventDefault();
});
stage.addEventListener("pointermove", (event) => {
  if (!drag) return;
  const dx = event.clientX - drag.x;
  const dy = event.clientY - drag.y;
  if (dx === 0 && dy === 0) return;
  drag = { x: event.clientX, y: event.clientY };
  turn(dx * 0.01, dy * 0.01, event.shiftKey || event.altKey);
  renderer.follow(sceneText());
});
const endDrag = () => {
  drag = null;
};
stage.addEventListener("pointerup", endDrag);
stage.addEventListener("pointercancel", endDrag);
stage.addEventListener(
  "wheel",
  (event) => {
    event.preventDefault();
    scene.camera = dollyCamera(scene.camera ?? {}, Math.exp(event.deltaY * 0.001));
    panel.refresh();
    showJson();
    renderer.follow(sceneText());
  },
  { passive: false },
);
stage.addEventListener("keydown", (event) => {
  const step = 0.1;
  const keys = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step] };
  if (keys[event.key]) {
    turn(...keys[event.key], event.shiftKey);
  } else if (event.key === "+" || event.key === "=" || event.key === "-") {
    scene.camera = dollyCamera(scene.camera ?? {}, event.key === "-" ? 1.1 : 0.9);
    panel.refresh();
    showJson();
  } else {
    return;
  }
  event.preventDefault();
  renderer.schedule(sceneText());
});

// ---- examples, share link, download ----

let defaultScene = null;

async function loadExample(index) {
  const example = EXAMPLES[index];
  if (example.scene === null) {
    if (!defaultScene) {
      const answer = await fetch("/v1/default-scene.json");
      if (!answer.ok) throw new Error("GET /v1/default-scene.json: " + answer.status);
      defaultScene = await answer.json();
    }
    return structuredClone(defaultScene);
  }
  return structuredClone(example.scene);
}

function useScene(next) {
  scene = next;
  selectedLight = 0;
  panel.selectedLight = 0;
  panel.build();
  showJson();
  renderer.schedule(sceneText());
}

const examples = $("examples");
EXAMPLES.forEach((example, i) => examples.append(new Option(example.name, String(i))));
examples.addEventListener("change", async () => {
  try {
    useScene(await loadExample(Number(examples.value)));
  } catch (error) {
    showProblems([], String(error));
  }
});

function encodeScene(text) {
  const bytes = new TextEncoder().encode(text);
  let binary = "";
  for (let i = 0; i < bytes.length; i += 0x8000) binary += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  return btoa(binary).replace(/\+/g, "-").replace(/\//g, "_").replace(/=+$/, "");
}

function decodeScene(encoded) {
  const binary = atob(encoded.replace(/-/g, "+").replace(/_/g, "/"));
  return new TextDecoder().decode(Uint8Array.from(binary, (c) => c.charCodeAt(0)));
}

function sceneFromFragment() {
  const match = /^#scene=([A-Za-z0-9_-]+)$/.exec(location.hash);
  if (!match) return null;
  try {
    return JSON.parse(decodeScene(match[1]));
  } catch (error) {
    showProblems([], "The link's scene could not be read: " + error.message);
    return null;
  }
}

$("share").addEventListener("click", async () => {
  const link = `${location.origin}${location.pathname}#scene=${encodeScene(sceneText())}`;
  history.replaceState(null, "", link);
  const output = $("share-link");
  output.value = link;
  output.hidden = false;
  output.select();
  try {
    await navigator.clipboard.writeText(link);
    $("share-status").textContent = "Link copied.";
  } catch (ignored) {
    $("share-status").textContent = "Copy the link from the field.";
  }
});
window.addEventListener("hashchange", () => {
  const shared = sceneFromFragment();
  if (shared) useScene(shared);
});

const EXTENSIONS = {
  "image/png": "png", "image/x-exr": "exr", "image/tiff": "tif", "image/jpeg": "jpg",
  "image/webp": "webp",
};
$("download").addEventListener("click", async () => {
  const type = $("format").value;
  let blob = type === "image/png" && frameText === sceneText() ? frameBlob : null;
  if (!blob) {
    const answer = await fetch("/v1/render", {
      method: "POST",
      headers: { "Content-Type": "application/json", Accept: type },
      body: sceneText(),
    });
    if (!answer.ok) {
      showProblems([], `Download: ${answer.status} ${await answer.text()}`);
      return;
    }
    blob = await answer.blob();
  }
  const link = Object.assign(document.createElement("a"), {
    href: URL.createObjectURL(blob),
    download: `halfway.${EXTENSIONS[type]}`,
  });
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(link.href), 10000);
});

// ---- start ----

(async () => {
  setState("idle");
  try {
    useScene(sceneFromFragment() ?? (await loadExample(0)));
  } catch (error) {
    showProblems([], String(error));
  }
})();
