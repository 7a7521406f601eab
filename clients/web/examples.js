// The examples picker's scenes: the daemon's embedded default scene, fetched from
// /v1/default-scene.json, then the gallery's (docs/gallery.md), generated from examples/ into
// gallery_examples.js by tools/make_web_gallery.py.

import { GALLERY } from "./gallery_examples.js";

export const EXAMPLES = [
  { name: "Default: gold sphere under a red light", scene: null },
  ...GALLERY.map(({ name, scene }) => ({ name, scene })),
];
