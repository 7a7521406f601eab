// The controls panel: every field of the scene as a labelled control bound to its JSON
// Pointer. A control writes the scene and says whether the structure changed (a light's kind,
// an object added); the panel can refresh every control's value from the scene (after an
// orbit) or be built again (after the JSON was edited).

import {
  PRIMITIVES,
  getAt,
  lightKind,
  primitiveOf,
  setAt,
  setLightKind,
  valueAt,
} from "./scene.js";

let nextId = 0;
const newId = () => `control-${(nextId += 1)}`;

function element(tag, attributes = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attributes)) {
    if (key === "class") node.className = value;
    else if (key === "text") node.textContent = value;
    else if (value !== undefined && value !== null && value !== false) node.setAttribute(key, value);
  }
  for (const child of children) if (child) node.append(child);
  return node;
}

const clamp01 = (x) => Math.min(1, Math.max(0, Number.isFinite(x) ? x : 0));
const toHex = (rgb) =>
  "#" + rgb.slice(0, 3).map((c) => Math.round(clamp01(c) * 255).toString(16).padStart(2, "0")).join("");
const fromHex = (hex) => [1, 3, 5].map((i) => Number((parseInt(hex.slice(i, i + 2), 16) / 255).toFixed(4)));

export class ControlPanel {
  // `onEdit({structural})`: the scene was changed by a control.
  constructor(container, { getScene, onEdit, onSelectLight }) {
    this.container = container;
    this.getScene = getScene;
    this.onEdit = onEdit;
    this.onSelectLight = onSelectLight;
    this.bindings = [];
    this.selectedLight = 0;
    this.open = new Set(["image", "lighting", "lights/0", "objects/0"]);
  }

  get scene() {
    return this.getScene();
  }

  bind(input, pointer, read, write, { structural = false, event = "input" } = {}) {
    const binding = { input, pointer, read, write };
    this.bindings.push(binding);
    input.dataset.pointer = pointer;
    read(this.scene, input);
    input.addEventListener(event, () => {
      if (write(this.scene, input) === false) return;
      this.onEdit({ structural, pointer });
    });
    return binding;
  }

  // A labelled row: the label, then the inputs, then room for an error message.
  row(labelText, inputs, hint) {
    const wrapper = element("div", { class: "row" });
    const label = element("label", { for: inputs[0].id, text: labelText });
    wrapper.append(label, element("span", { class: "inputs" }, ...inputs));
    if (hint) wrapper.append(element("small", { class: "hint", text: hint }));
    return wrapper;
  }

  number(pointer, labelText, { step = "any", min, max, integer = false, hint } = {}) {
    const input = element("input", { id: newId(), type: "number", step: integer ? 1 : step, min, max, inputmode: "decimal" });
    this.bind(
      input,
      pointer,
      (scene, node) => {
        const value = valueAt(scene, pointer);
        node.value = typeof value === "number" ? String(value) : "";
      },
      (scene, node) => {
        if (node.value.trim() === "") return false;
        const value = Number(node.value);
        if (!Number.isFinite(value)) return false;
        setAt(scene, pointer, value);
        return true;
      },
    );
    return this.row(labelText, [input], hint);
  }

  select(pointer, labelText, options, { structural = false, write } = {}) {
    const input = element("select", { id: newId() });
    for (const [value, text] of options) input.append(element("option", { value, text }));
    this.bind(
      input,
      pointer,
      (scene, node) => {
        node.value = String(valueAt(scene, pointer));
      },
      write ?? ((scene, node) => setAt(scene, pointer, node.value)),
      { structural, event: "change" },
    );
    return this.row(labelText, [input]);
  }

  checkbox(pointer, labelText) {
    const input = element("input", { id: newId(), type: "checkbox" });
    this.bind(
      input,
      pointer,
      (scene, node) => {
        node.checked = Boolean(valueAt(scene, pointer));
      },
      (scene, node) => setAt(scene, pointer, node.checked),
      { event: "change" },
    );
    return this.row(labelText, [input]);
  }

  // A colour term: RGB by a colour picker (components in [0, 1]; the JSON takes any), alpha as
  // a number.
  colour(pointer, labelText, { alpha = true } = {}) {
    const picker = element("input", { id: newId(), type: "color" });
    this.bind(
      picker,
      pointer,
      (scene, node) => {
        node.value = toHex(valueAt(scene, pointer) ?? [0, 0, 0, 1]);
      },
      (scene, node) => {
        const old = valueAt(scene, pointer) ?? [0, 0, 0, 1];
        setAt(scene, pointer, [...fromHex(node.value), old.length > 3 ? old[3] : 1]);
      },
    );
    const inputs = [picker];
    if (alpha) {
      const a = element("input", {
        id: newId(),
        type: "number",
        step: "0.05",
        min: 0,
        max: 1,
        "aria-label": `${labelText} alpha`,
        class: "alpha",
      });
      this.bind(
        a,
        pointer + "/3",
        (scene, node) => {
          const c = valueAt(scene, pointer) ?? [0, 0, 0, 1];
          node.value = String(c.length > 3 ? c[3] : 1);
        },
        (scene, node) => {
          if (node.value.trim() === "" || !Number.isFinite(Number(node.value))) return false;
          const c = [...(valueAt(scene, pointer) ?? [0, 0, 0, 1])];
          while (c.length < 4) c.push(1);
          c[3] = Number(node.value);
          setAt(scene, pointer, c);
          return true;
        },
      );
      inputs.push(element("span", { class: "unit", text: "α" }), a);
    }
    return this.row(labelText, inputs);
  }

  // A vector of `n` numbers (the first n of the array when it is longer: a light's x, y, z).
  vector(pointer, labelText, n = 3, names = ["x", "y", "z", "w"]) {
    const inputs = [];
    for (let i = 0; i < n; i += 1) {
      const input = element("input", {
        id: newId(),
        type: "number",
        step: "any",
        class: "component",
        "aria-label": `${labelText} ${names[i]}`,
      });
      this.bind(
        input,
        `${pointer}/${i}`,
        (scene, node) => {
          const v = valueAt(scene, pointer);
          node.value = Array.isArray(v) && typeof v[i] === "number" ? String(v[i]) : "";
        },
        (scene, node) => {
          if (node.value.trim() === "" || !Number.isFinite(Number(node.value))) return false;
          setAt(scene, `${pointer}/${i}`, Number(node.value));
          return true;
        },
      );
      inputs.push(input);
    }
    return this.row(labelText, inputs);
  }

  button(text, action, attributes = {}) {
    const node = element("button", { type: "button", text, ...attributes });
    node.addEventListener("click", () => {
      action(this.scene);
      this.onEdit({ structural: true });
    });
    return node;
  }

  section(key, title, ...children) {
    const details = element("details", { "data-section": key });
    if (this.open.has(key)) details.open = true;
    details.addEventListener("toggle", () => (details.open ? this.open.add(key) : this.open.delete(key)));
    details.append(element("summary", { text: title }), ...children);
    return details;
  }

  build() {
    const focused = document.activeElement?.dataset?.pointer;
    this.bindings = [];
    const scene = this.scene;
    const parts = [
      this.section(
        "image",
        "Image",
        this.number("/image/width", "Width (px)", { integer: true, min: 1 }),
        this.number("/image/height", "Height (px)", { integer: true, min: 1 }),
        this.select("/image/samples", "Samples (MSAA)", [["1", "1"], ["2", "2"], ["4", "4"], ["8", "8"]], {
          write: (s, node) => setAt(s, "/image/samples", Number(node.value)),
        }),
        this.colour("/image/background", "Background"),
      ),
      this.section(
        "lighting",
        "Lighting model and shading",
        this.select("/model", "Lighting model", [["blinn-phong", "Blinn-Phong"], ["phong", "Phong"]]),
        this.select("/shading", "Shading", [["vertex", "per vertex (Gouraud)"], ["fragment", "per fragment"]]),
        this.colour("/ambient", "Global ambient"),
      ),
      this.cameraSection(),
      ...this.lightSections(scene),
      ...this.materialSections(scene),
      ...this.objectSections(scene),
    ];
    this.container.replaceChildren(...parts);
    if (focused) this.container.querySelector(`[data-pointer="${CSS.escape(focused)}"]`)?.focus();
  }

  cameraSection() {
    const projection = valueAt(this.scene, "/camera/projection");
    const rows = [
      this.vector("/camera/eye", "Eye"),
      this.vector("/camera/at", "Target"),
      this.vector("/camera/up", "Up"),
      this.select("/camera/projection", "Projection", [["perspective", "perspective"], ["orthographic", "orthographic"]], {
        structural: true,
        write: (s, node) => {
          s.camera = s.camera ?? {};
          s.camera.projection = node.value;
          if (node.value === "orthographic") delete s.camera.fovy;
          else for (const k of ["left", "right", "bottom", "top"]) delete s.camera[k];
        },
      }),
    ];
    if (projection === "perspective") rows.push(this.number("/camera/fovy", "Field of view (°)", { min: 0, max: 180 }));
    rows.push(this.number("/camera/near", "Near"), this.number("/camera/far", "Far"));
    return this.section("camera", "Camera", ...rows);
  }

  lightSections(scene) {
    const lights = Array.isArray(scene.lights) ? scene.lights : [];
    const sections = lights.map((light, i) => {
      const base = `/lights/${i}`;
      const kind = lightKind(light);
      const radio = element("input", { type: "radio", name: "selected-light", id: newId(), value: String(i) });
      radio.checked = i === this.selectedLight;
      radio.addEventListener("change", () => {
        this.selectedLight = i;
        this.onSelectLight(i);
      });
      const rows = [
        this.row("Moved by Shift-drag", [radio]),
        this.select(`${base}/position/3`, "Kind", [["point", "point"], ["directional", "directional"], ["spot", "spot"]], {
          structural: true,
          write: (s, node) => setLightKind(s.lights[i], node.value, valueAt(s, "/camera/at")),
        }),
      ];
      // The kind select reads the kind, not w.
      const kindSelect = rows[1].querySelector("select");
      const binding = this.bindings[this.bindings.length - 1];
      binding.read = (s, node) => {
        node.value = lightKind(s.lights?.[i] ?? {});
      };
      binding.read(scene, kindSelect);
      rows.push(this.vector(`${base}/position`, kind === "directional" ? "Direction to the light" : "Position"));
      rows.push(this.select(`${base}/frame`, "Frame", [["world", "world"], ["eye", "eye"]]));
      rows.push(this.colour(`${base}/ambient`, "Ambient"));
      rows.push(this.colour(`${base}/diffuse`, "Diffuse"));
      rows.push(this.colour(`${base}/specular`, "Specular"));
      if (kind !== "directional") rows.push(this.vector(`${base}/attenuation`, "Attenuation", 3, ["constant", "linear", "quadratic"]));
      if (kind === "spot") {
        rows.push(this.vector(`${base}/spot/direction`, "Spot direction"));
        rows.push(this.number(`${base}/spot/cutoff`, "Spot cutoff (°)", { min: 0, max: 180, hint: "0 to 90, or 180 for no cone" }));
        rows.push(this.number(`${base}/spot/exponent`, "Spot exponent", { min: 0 }));
      }
      rows.push(
        this.button(`Remove light ${i + 1}`, (s) => {
          s.lights.splice(i, 1);
          this.selectedLight = Math.min(this.selectedLight, Math.max(0, s.lights.length - 1));
        }),
      );
      return this.section(`lights/${i}`, `Light ${i + 1} (${kind})`, ...rows);
    });
    sections.push(
      element(
        "p",
        { class: "actions" },
        this.button("Add a light", (s) => {
          s.lights = Array.isArray(s.lights) ? s.lights : [];
          s.lights.push({ position: [2, 2, 2, 1], diffuse: [1, 1, 1, 1], specular: [1, 1, 1, 1] });
          this.open.add(`lights/${s.lights.length - 1}`);
        }),
      ),
    );
    return sections;
  }

  materialRows(base) {
    return [
      this.colour(`${base}/ambient`, "Ambient"),
      this.colour(`${base}/diffuse`, "Diffuse"),
      this.colour(`${base}/specular`, "Specular"),
      this.colour(`${base}/emission`, "Emission"),
      this.number(`${base}/shininess`, "Shininess", { min: 0 }),
    ];
  }

  materialSections(scene) {
    const materials = scene.materials && typeof scene.materials === "object" ? scene.materials : {};
    const sections = Object.keys(materials).map((name) =>
      this.section(`materials/${name}`, `Material “${name}”`, ...this.materialRows(`/materials/${name.replace(/~/g, "~0").replace(/\//g, "~1")}`)),
    );
    sections.push(
      element(
        "p",
        { class: "actions" },
        this.button("Add a material", (s) => {
          s.materials = s.materials ?? {};
          let n = Object.keys(s.materials).length + 1;
          while (`material${n}` in s.materials) n += 1;
          s.materials[`material${n}`] = { diffuse: [0.8, 0.8, 0.8, 1], specular: [0.5, 0.5, 0.5, 1], shininess: 30 };
          this.open.add(`materials/material${n}`);
        }),
      ),
    );
    return sections;
  }

  tessellation(base, kind) {
    const rows = [];
    const mesh = getAt(this.scene, base) ?? {};
    const automatic = mesh.slices === "auto" || mesh.stacks === "auto";
    const auto = element("input", { type: "checkbox", id: newId() });
    this.bind(
      auto,
      `${base}/slices`,
      (s, node) => {
        const m = getAt(s, base) ?? {};
        node.checked = m.slices === "auto" || m.stacks === "auto";
      },
      (s, node) => {
        const m = getAt(s, base) ?? {};
        if (node.checked) {
          m.slices = "auto";
          m.stacks = "auto";
        } else {
          m.slices = kind === "torus" ? 48 : 32;
          m.stacks = kind === "torus" ? 24 : 16;
          delete m.max_error;
        }
        setAt(s, base, m);
      },
      { structural: true, event: "change" },
    );
    rows.push(this.row("Tessellation by error budget (auto)", [auto]));
    if (automatic) {
      rows.push(this.number(`${base}/max_error`, "Error budget (8-bit levels)", { min: 0, max: 255, hint: "the worst shading error allowed" }));
    } else {
      rows.push(this.number(`${base}/slices`, "Slices", { integer: true, min: 3 }));
      rows.push(this.number(`${base}/stacks`, "Stacks", { integer: true, min: 2 }));
    }
    return rows;
  }

  meshRows(base, kind) {
    switch (kind) {
      case "sphere":
        return [this.number(`${base}/radius`, "Radius", { min: 0 }), ...this.tessellation(base, kind)];
      case "torus":
        return [
          this.number(`${base}/major_radius`, "Major radius", { min: 0 }),
          this.number(`${base}/minor_radius`, "Minor radius", { min: 0 }),
          ...this.tessellation(base, kind),
        ];
      case "box":
        return [this.vector(`${base}/size`, "Size")];
      case "plane":
        return [this.vector(`${base}/size`, "Size", 2, ["x", "z"]), this.vector(`${base}/divisions`, "Divisions", 2, ["x", "z"])];
      case "cylinder":
      case "cone":
        return [
          this.number(`${base}/radius`, "Radius", { min: 0 }),
          this.number(`${base}/height`, "Height", { min: 0 }),
          this.number(`${base}/slices`, "Slices", { integer: true, min: 3 }),
          this.number(`${base}/stacks`, "Stacks", { integer: true, min: 1 }),
          this.checkbox(`${base}/${kind === "cone" ? "cap" : "caps"}`, kind === "cone" ? "Cap" : "Caps"),
        ];
      default:
        return [element("p", { class: "hint", text: "An explicit mesh: edit its positions and faces in the JSON." })];
    }
  }

  transformRows(base, object) {
    const rows = [];
    const steps = Array.isArray(object.transform) ? object.transform : [];
    if (object.transform && !Array.isArray(object.transform)) {
      rows.push(element("p", { class: "hint", text: "A 4×4 matrix transform: edit it in the JSON." }));
      return rows;
    }
    steps.forEach((step, k) => {
      const at = `${base}/transform/${k}`;
      if ("translate" in step) rows.push(this.vector(`${at}/translate`, `Step ${k + 1}: translate`));
      else if ("scale" in step) rows.push(this.vector(`${at}/scale`, `Step ${k + 1}: scale`));
      else if ("rotate" in step) {
        rows.push(this.number(`${at}/rotate/angle`, `Step ${k + 1}: rotate (°)`));
        rows.push(this.vector(`${at}/rotate/axis`, `Step ${k + 1}: rotation axis`));
      }
      rows.push(this.button(`Remove step ${k + 1}`, (s) => getAt(s, `${base}/transform`).splice(k, 1), { class: "small" }));
    });
    const add = (name, value) =>
      this.button(`Add ${name}`, (s) => {
        const o = getAt(s, base);
        o.transform = Array.isArray(o.transform) ? o.transform : [];
        o.transform.push(structuredClone(value));
      }, { class: "small" });
    rows.push(
      element(
        "p",
        { class: "actions" },
        add("translate", { translate: [0, 0, 0] }),
        add("rotate", { rotate: { angle: 0, axis: [0, 1, 0] } }),
        add("scale", { scale: [1, 1, 1] }),
      ),
    );
    return rows;
  }

  objectSections(scene) {
    const objects = Array.isArray(scene.objects) ? scene.objects : [];
    const names = Object.keys(scene.materials && typeof scene.materials === "object" ? scene.materials : {});
    const sections = objects.map((object, i) => {
      const base = `/objects/${i}`;
      const kind = primitiveOf(object.mesh);
      const kinds = PRIMITIVES.map((p) => [p, p]);
      if (kind === "explicit") kinds.push(["explicit", "explicit mesh"]);
      const rows = [
        this.select(`${base}/mesh`, "Primitive", kinds, {
          structural: true,
          write: (s, node) => {
            if (node.value !== "explicit") s.objects[i].mesh = { [node.value]: {} };
          },
        }),
      ];
      const primitiveBinding = this.bindings[this.bindings.length - 1];
      primitiveBinding.read = (s, node) => {
        node.value = primitiveOf(s.objects?.[i]?.mesh) ?? "sphere";
      };
      primitiveBinding.read(scene, primitiveBinding.input);
      rows.push(...this.meshRows(`${base}/mesh/${kind}`, kind));
      const inline = object.material && typeof object.material === "object";
      const choices = [["", "the default material"], ...names.map((n) => [n, n]), ["(inline)", "its own (inline)"]];
      rows.push(
        this.select(`${base}/material`, "Material", choices, {
          structural: true,
          write: (s, node) => {
            const o = s.objects[i];
            if (node.value === "") delete o.material;
            else if (node.value === "(inline)") o.material = { diffuse: [0.8, 0.8, 0.8, 1] };
            else o.material = node.value;
          },
        }),
      );
      const materialBinding = this.bindings[this.bindings.length - 1];
      materialBinding.read = (s, node) => {
        const m = s.objects?.[i]?.material;
        node.value = m === undefined ? "" : typeof m === "object" ? "(inline)" : m;
      };
      materialBinding.read(scene, materialBinding.input);
      if (inline) rows.push(...this.materialRows(`${base}/material`));
      rows.push(...this.transformRows(base, object));
      rows.push(this.button(`Remove object ${i + 1}`, (s) => s.objects.splice(i, 1)));
      return this.section(`objects/${i}`, `Object ${i + 1} (${kind ?? "?"})`, ...rows);
    });
    sections.push(
      element(
        "p",
        { class: "actions" },
        this.button("Add a sphere", (s) => {
          s.objects = Array.isArray(s.objects) ? s.objects : [];
          s.objects.push({ mesh: { sphere: { radius: 0.5 } }, transform: [{ translate: [1, 0, 0] }] });
          this.open.add(`objects/${s.objects.length - 1}`);
        }),
      ),
    );
    return sections;
  }

  // Every control's value from the scene again, except the one being typed into.
  refresh() {
    for (const { input, read } of this.bindings) {
      if (input !== document.activeElement) read(this.scene, input);
    }
  }

  // The controls that show `pointer`: the one bound to it, else the nearest ancestor's, else
  // the first under it.
  controlsFor(pointer) {
    const exact = this.bindings.filter((b) => b.pointer === pointer);
    if (exact.length) return exact.map((b) => b.input);
    let best = [];
    let bestLength = -1;
    for (const b of this.bindings) {
      if (pointer.startsWith(b.pointer + "/") && b.pointer.length > bestLength) {
        bestLength = b.pointer.length;
        best = [b.input];
      }
    }
    if (best.length) return best;
    const under = this.bindings.find((b) => b.pointer.startsWith(pointer + "/"));
    return under ? [under.input] : [];
  }

  clearErrors() {
    for (const node of this.container.querySelectorAll(".control-error")) node.remove();
    for (const node of this.container.querySelectorAll("[aria-invalid]")) {
      node.removeAttribute("aria-invalid");
      node.removeAttribute("aria-describedby");
    }
  }

  // Marks the control of each entry of errors[]; returns the first control marked.
  showErrors(errors) {
    this.clearErrors();
    let first = null;
    for (const entry of errors) {
      if (typeof entry.pointer !== "string") continue;
      for (const input of this.controlsFor(entry.pointer)) {
        input.setAttribute("aria-invalid", "true");
        const row = input.closest(".row");
        let message = row?.querySelector(".control-error");
        if (row && !message) {
          message = element("span", { class: "control-error", id: newId(), role: "alert" });
          row.append(message);
        }
        if (message) {
          message.textContent = (message.textContent ? message.textContent + "; " : "") + entry.detail;
          input.setAttribute("aria-describedby", message.id);
        }
        const details = input.closest("details");
        if (details) details.open = true;
        first = first ?? input;
      }
    }
    return first;
  }
}

