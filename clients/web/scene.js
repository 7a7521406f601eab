// The scene as JSON (docs/scene.md): JSON Pointer access, and the defaults the parser fills
// in, so that a control can show a field the scene leaves out and write it back.

export function parsePointer(pointer) {
  if (pointer === "") return [];
  return pointer.slice(1).split("/").map((t) => t.replace(/~1/g, "/").replace(/~0/g, "~"));
}

export function pointerOf(tokens) {
  return tokens.map((t) => "/" + String(t).replace(/~/g, "~0").replace(/\//g, "~1")).join("");
}

export function getAt(document, pointer) {
  let node = document;
  for (const token of parsePointer(pointer)) {
    if (node === null || typeof node !== "object" || !(token in node)) return undefined;
    node = node[token];
  }
  return node;
}

// Sets the value at `pointer`, making the objects on the way (from their defaults where the
// scene leaves a whole array out, as for /camera/eye/0).
export function setAt(document, pointer, value) {
  const tokens = parsePointer(pointer);
  let node = document;
  for (let i = 0; i < tokens.length - 1; i += 1) {
    const token = tokens[i];
    if (node[token] === undefined || node[token] === null || typeof node[token] !== "object") {
      const fallback = defaultAt(pointerOf(tokens.slice(0, i + 1)));
      node[token] = fallback !== undefined ? structuredClone(fallback) : {};
    }
    node = node[token];
  }
  node[tokens[tokens.length - 1]] = value;
}

export function deleteAt(document, pointer) {
  const tokens = parsePointer(pointer);
  const parent = getAt(document, pointerOf(tokens.slice(0, -1)));
  if (parent && typeof parent === "object") delete parent[tokens[tokens.length - 1]];
}

// docs/scene.md's defaults, by pointer pattern ("*" is one index or name).
const DEFAULTS = [
  ["/image/width", 512],
  ["/image/height", 512],
  ["/image/background", [0, 0, 0, 1]],
  ["/image/samples", 1],
  ["/camera/eye", [0, 0, 3]],
  ["/camera/at", [0, 0, 0]],
  ["/camera/up", [0, 1, 0]],
  ["/camera/projection", "perspective"],
  ["/camera/fovy", 45],
  ["/camera/near", 0.1],
  ["/camera/far", 100],
  ["/shading", "vertex"],
  ["/model", "blinn-phong"],
  ["/ambient", [0, 0, 0, 1]],
  ["/lights/*/frame", "world"],
  ["/lights/*/ambient", [0, 0, 0, 1]],
  ["/lights/*/diffuse", [1, 1, 1, 1]],
  ["/lights/*/specular", [1, 1, 1, 1]],
  ["/lights/*/attenuation", [1, 0, 0]],
  ["/lights/*/spot/exponent", 0],
  ["/materials/*/ambient", [0.2, 0.2, 0.2, 1]],
  ["/materials/*/diffuse", [0.8, 0.8, 0.8, 1]],
  ["/materials/*/specular", [0, 0, 0, 1]],
  ["/materials/*/emission", [0, 0, 0, 1]],
  ["/materials/*/shininess", 0],
  ["/objects/*/material/ambient", [0.2, 0.2, 0.2, 1]],
  ["/objects/*/material/diffuse", [0.8, 0.8, 0.8, 1]],
  ["/objects/*/material/specular", [0, 0, 0, 1]],
  ["/objects/*/material/emission", [0, 0, 0, 1]],
  ["/objects/*/material/shininess", 0],
  ["/objects/*/mesh/sphere/radius", 1],
  ["/objects/*/mesh/sphere/slices", 32],
  ["/objects/*/mesh/sphere/stacks", 16],
  ["/objects/*/mesh/sphere/max_error", 1],
  ["/objects/*/mesh/box/size", [1, 1, 1]],
  ["/objects/*/mesh/plane/size", [2, 2]],
  ["/objects/*/mesh/plane/divisions", [1, 1]],
  ["/objects/*/mesh/cylinder/radius", 0.5],
  ["/objects/*/mesh/cylinder/height", 1],
  ["/objects/*/mesh/cylinder/slices", 32],
  ["/objects/*/mesh/cylinder/stacks", 1],
  ["/objects/*/mesh/cylinder/caps", true],
  ["/objects/*/mesh/cone/radius", 0.5],
  ["/objects/*/mesh/cone/height", 1],
  ["/objects/*/mesh/cone/slices", 32],
  ["/objects/*/mesh/cone/stacks", 1],
  ["/objects/*/mesh/cone/cap", true],
  ["/objects/*/mesh/torus/major_radius", 0.75],
  ["/objects/*/mesh/torus/minor_radius", 0.25],
  ["/objects/*/mesh/torus/slices", 48],
  ["/objects/*/mesh/torus/stacks", 24],
  ["/objects/*/mesh/torus/max_error", 1],
  ["/output/compression", "fast"],
];

function matches(pattern, tokens) {
  const expected = parsePointer(pattern);
  return expected.length === tokens.length && expected.every((t, i) => t === "*" || t === tokens[i]);
}

export function defaultAt(pointer) {
  const tokens = parsePointer(pointer);
  for (const [pattern, value] of DEFAULTS) {
    if (matches(pattern, tokens)) return value;
  }
  // An element of an array with a default: /camera/eye/0.
  if (tokens.length > 0 && /^\d+$/.test(tokens[tokens.length - 1])) {
    const whole = defaultAt(pointerOf(tokens.slice(0, -1)));
    if (Array.isArray(whole)) return whole[Number(tokens[tokens.length - 1])];
  }
  return undefined;
}

// The value at `pointer`, or the default the parser would use.
export function valueAt(document, pointer) {
  const value = getAt(document, pointer);
  return value !== undefined ? value : defaultAt(pointer);
}

export const PRIMITIVES = ["sphere", "box", "plane", "cylinder", "cone", "torus"];

// "point", "directional" or "spot", from the light's position w and spot.
export function lightKind(light) {
  const w = Array.isArray(light.position) ? light.position[3] : 1;
  if (w === 0) return "directional";
  return light.spot ? "spot" : "point";
}

// The light made into `kind`, keeping what carries over.
export function setLightKind(light, kind, target) {
  const position = Array.isArray(light.position) ? [...light.position] : [1, 2, 3, 1];
  if (kind === "directional") {
    position[3] = 0;
    delete light.spot;
    delete light.attenuation;
  } else {
    if (position[3] === 0) position[3] = 1;
    if (kind === "point") delete light.spot;
    if (kind === "spot" && !light.spot) {
      const p = position.slice(0, 3).map((v) => v / position[3]);
      const direction = [0, 1, 2].map((i) => target[i] - p[i]);
      light.spot = { direction, cutoff: 30, exponent: 8 };
    }
  }
  light.position = position;
  return light;
}

export function primitiveOf(mesh) {
  if (!mesh || typeof mesh !== "object") return undefined;
  if ("positions" in mesh) return "explicit";
  return PRIMITIVES.find((name) => name in mesh);
}
