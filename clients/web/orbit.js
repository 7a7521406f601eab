// Direct manipulation: the camera orbits its target and dollies toward it; a light orbits the
// target the same way. Angles in radians, about the camera's up vector.

const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const scale = (a, k) => [a[0] * k, a[1] * k, a[2] * k];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const length = (a) => Math.sqrt(dot(a, a));
const normalize = (a) => scale(a, 1 / (length(a) || 1));

// Rodrigues: `v` turned by `angle` about the unit `axis`.
function rotate(v, axis, angle) {
  const c = Math.cos(angle);
  const s = Math.sin(angle);
  return add(add(scale(v, c), scale(cross(axis, v), s)), scale(axis, dot(axis, v) * (1 - c)));
}

// Rounded for the JSON view: 6 significant digits are far below a pixel.
const tidy = (v) => v.map((x) => Number(x.toPrecision(6)));

// `offset` (from the target) turned by `yaw` about `up` and `pitch` about the horizontal axis,
// never past 1 degree from the pole (where up and the view would be parallel: a degenerate
// camera).
export function orbitOffset(offset, up, yaw, pitch) {
  const u = normalize(up);
  let turned = rotate(offset, u, yaw);
  const side = cross(u, turned);
  if (length(side) > 0) {
    const candidate = rotate(turned, normalize(side), pitch);
    const elevation = Math.asin(Math.max(-1, Math.min(1, dot(normalize(candidate), u))));
    if (Math.abs(elevation) < (89 * Math.PI) / 180) turned = candidate;
  }
  return turned;
}

export function orbitCamera(camera, yaw, pitch) {
  const at = camera.at ?? [0, 0, 0];
  const eye = camera.eye ?? [0, 0, 3];
  const up = camera.up ?? [0, 1, 0];
  return { ...camera, eye: tidy(add(at, orbitOffset(sub(eye, at), up, -yaw, -pitch))) };
}

// Closer (factor < 1) or farther, never nearer than 1e-3 of the distance it had.
export function dollyCamera(camera, factor) {
  const at = camera.at ?? [0, 0, 0];
  const eye = camera.eye ?? [0, 0, 3];
  const k = Math.max(factor, 1e-3);
  return { ...camera, eye: tidy(add(at, scale(sub(eye, at), k))) };
}

// A light's homogeneous position orbited about the target (a directional light's direction
// about the origin).
export function orbitLight(position, camera, yaw, pitch) {
  const at = camera.at ?? [0, 0, 0];
  const up = camera.up ?? [0, 1, 0];
  const w = position[3];
  if (w === 0) {
    return [...tidy(orbitOffset(position.slice(0, 3), up, yaw, pitch)), 0];
  }
  const p = scale(position.slice(0, 3), 1 / w);
  return [...tidy(scale(add(at, orbitOffset(sub(p, at), up, yaw, pitch)), w)), w];
}
