// The examples picker's scenes (a set of the page's own until a gallery exists). The first is
// the daemon's embedded default scene, fetched from /v1/default-scene.json.

export const EXAMPLES = [
  { name: "Default: gold sphere under a red light", scene: null },
  {
    name: "Three coloured lights, fragment shading, auto tessellation",
    scene: {
      image: { width: 512, height: 512, background: [0.05, 0.05, 0.08, 1] },
      shading: "fragment",
      lights: [
        { position: [-2, 1, 2, 1], diffuse: [1, 0.1, 0.1], specular: [1, 0.4, 0.4] },
        { position: [2, 1, 2, 1], diffuse: [0.1, 1, 0.1], specular: [0.4, 1, 0.4] },
        { position: [0, -2, 2, 1], diffuse: [0.1, 0.1, 1], specular: [0.4, 0.4, 1] },
      ],
      materials: { white: { ambient: [0, 0, 0], diffuse: [0.8, 0.8, 0.8], specular: [0.6, 0.6, 0.6], shininess: 40 } },
      objects: [{ mesh: { sphere: { slices: "auto", stacks: "auto", max_error: 1 } }, material: "white" }],
    },
  },
  {
    name: "Spot light on a floor",
    scene: {
      image: { width: 640, height: 480 },
      camera: { eye: [0, 2.2, 4], at: [0, 0.3, 0], fovy: 40 },
      shading: "fragment",
      ambient: [0.05, 0.05, 0.05, 1],
      lights: [
        {
          position: [0, 3, 1, 1],
          diffuse: [1, 0.95, 0.8],
          specular: [1, 1, 1],
          spot: { direction: [0, -1, -0.3], cutoff: 35, exponent: 10 },
        },
      ],
      materials: {
        floor: { diffuse: [0.6, 0.6, 0.65], specular: [0.1, 0.1, 0.1], shininess: 10 },
        red: { diffuse: [0.8, 0.1, 0.1], specular: [0.8, 0.8, 0.8], shininess: 80 },
      },
      objects: [
        { mesh: { plane: { size: [6, 6], divisions: [1, 1] } }, material: "floor" },
        {
          mesh: { sphere: { radius: 0.6, slices: 96, stacks: 48 } },
          material: "red",
          transform: [{ translate: [0, 0.6, 0] }],
        },
      ],
    },
  },
  {
    name: "Torus under a directional light, Phong",
    scene: {
      camera: { eye: [0, 2, 2.5] },
      model: "phong",
      lights: [{ position: [1, 1, 1, 0], ambient: [0.1, 0.1, 0.1], diffuse: [0.9, 0.9, 0.8], specular: [1, 1, 1] }],
      materials: { copper: { ambient: [0.19, 0.07, 0.02], diffuse: [0.7, 0.27, 0.08], specular: [0.26, 0.14, 0.09], shininess: 13 } },
      objects: [{ mesh: { torus: { major_radius: 0.75, minor_radius: 0.25, slices: 96, stacks: 48 } }, material: "copper" }],
    },
  },
  {
    name: "Emission and global ambient: a turned box",
    scene: {
      ambient: [0.3, 0.3, 0.3, 1],
      shading: "fragment",
      lights: [{ position: [2, 3, 4, 1], attenuation: [1, 0.05, 0.01] }],
      objects: [
        {
          mesh: { box: { size: [1.2, 1.2, 1.2] } },
          material: { ambient: [0.2, 0.2, 0.5], diffuse: [0.3, 0.3, 0.8], emission: [0.1, 0, 0.1], specular: [0.5, 0.5, 0.5], shininess: 30 },
          transform: [{ rotate: { angle: 30, axis: [1, 1, 0] } }],
        },
      ],
    },
  },
];
