// The road view's mapping between metres on the road and canvas pixels: no state, no imports.

/** The mapping between road metres and canvas CSS pixels. */
export class View {
  constructor() {
    this.w = 800;
    this.h = 400;
    this.ppm = 7; // pixels per metre, longitudinal
    this.lat = 1; // lateral exaggeration
    this.cx = 10; // world x (lateral) at the canvas centre
    this.cy = 0; // world y (longitudinal) at the canvas centre
  }
  sx(y) { return (y - this.cy) * this.ppm + this.w / 2; }
  sy(x) { return (x - this.cx) * this.ppm * this.lat + this.h / 2; }
  worldY(px) { return (px - this.w / 2) / this.ppm + this.cy; }
  worldX(py) { return (py - this.h / 2) / (this.ppm * this.lat) + this.cx; }
  get spanM() { return this.w / this.ppm; }
}
