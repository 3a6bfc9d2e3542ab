// The 3D view: scan, plate, landmarks and the fit heat map of one design, as `view.json` gives
// them (meshes as {v: [x, y, z, …], f: [a, b, c, …], value: […]}, in the scan's units).
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

// The same colour ramp as report.html, from low (blue) to high (red).
const ramp = [[0.19, 0.25, 0.65], [0.10, 0.60, 0.80], [0.30, 0.78, 0.35], [0.96, 0.84, 0.20], [0.84, 0.18, 0.15]];

export function colour(t) {
  t = Math.min(1, Math.max(0, t)) * (ramp.length - 1);
  const i = Math.min(ramp.length - 2, Math.floor(t)), f = t - i;
  return ramp[i].map((c, k) => c + f * (ramp[i + 1][k] - c));
}

function geometry(mesh, scale) {
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(mesh.v, 3));
  g.setIndex(mesh.f);
  if (scale && mesh.value) {
    const colours = new Float32Array(mesh.value.length * 3);
    mesh.value.forEach((v, i) => colours.set(colour((v - scale[0]) / (scale[1] - scale[0])), 3 * i));
    g.setAttribute('color', new THREE.BufferAttribute(colours, 3));
  }
  g.computeVertexNormals();
  return g;
}

export class Viewer {
  constructor(box) {
    this.box = box;
    this.renderer = null;
    try {
      this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    } catch (e) {
      box.textContent = 'This browser cannot show WebGL.';
      return;
    }
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    box.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xf7f7f7);
    this.camera = new THREE.PerspectiveCamera(35, 1, 0.1, 5000);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x888888, 0.7));
    const sun = new THREE.DirectionalLight(0xffffff, 0.6);
    this.camera.add(sun);
    this.scene.add(this.camera);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener('change', () => this.draw());
    this.pivot = new THREE.Group();
    this.scene.add(this.pivot);
    this.parts = {};
    this.options = { scan: true, plate: true, landmarks: true, fit: false, opacity: 1 };
    new ResizeObserver(() => this.resize()).observe(box);
    this.resize();
  }

  resize() {
    if (!this.renderer) return;
    const w = this.box.clientWidth || 600, h = this.box.clientHeight || 400;
    this.renderer.setSize(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.draw();
  }

  clear() {
    for (const part of Object.values(this.parts)) {
      this.pivot.remove(part);
      part.traverse(o => { if (o.geometry) o.geometry.dispose(); if (o.material) o.material.dispose(); });
    }
    this.parts = {};
  }

  /// Shows a scan alone ({scan}) or a design ({scan, plate, intaglio, landmarks, view, scales}).
  show(data) {
    if (!this.renderer) return;
    const keepCamera = this.data && this.data.scan && data.scan && this.data.scan.v.length === data.scan.v.length;
    this.clear();
    this.data = data;
    const scan = new THREE.Mesh(geometry(data.scan), new THREE.MeshLambertMaterial(
      { color: 0xd8c2b2, side: THREE.DoubleSide, transparent: true, opacity: 0.6 }));
    this.parts.scan = scan;
    const bounds = new THREE.Box3().setFromBufferAttribute(scan.geometry.attributes.position);
    const radius = bounds.getSize(new THREE.Vector3()).length() / 2;
    if (data.plate) {
      this.parts.plate = new THREE.Mesh(geometry(data.plate), new THREE.MeshLambertMaterial(
        { color: 0x5a8cdc, transparent: true, opacity: this.options.opacity }));
    }
    if (data.intaglio && data.scales) {
      // The intaglio lies on the scan: drawn a little nearer, so that the scan does not show through.
      this.parts.fit = new THREE.Mesh(geometry(data.intaglio, data.scales.fit), new THREE.MeshLambertMaterial(
        { vertexColors: true, side: THREE.DoubleSide, polygonOffset: true, polygonOffsetFactor: -2, polygonOffsetUnits: -4 }));
    }
    if (data.landmarks) {
      const marks = new THREE.Group();
      for (const [name, p] of Object.entries(data.landmarks)) {
        const s = new THREE.Mesh(new THREE.SphereGeometry(radius / 60, 12, 8), new THREE.MeshLambertMaterial({ color: 0xd01010 }));
        s.position.set(p[0], p[1], p[2]);
        s.name = name;
        marks.add(s);
      }
      this.parts.landmarks = marks;
    }
    // Centred on the scan; turned so that the palate is seen from below when the design says how.
    const centre = bounds.getCenter(new THREE.Vector3());
    for (const part of Object.values(this.parts)) {
      part.position.copy(centre).multiplyScalar(-1);
      this.pivot.add(part);
    }
    this.orient(data.view || null);
    if (!keepCamera) {
      this.camera.position.set(0, 0, 3 * radius);
      this.controls.target.set(0, 0, 0);
      this.controls.update();
    }
    this.apply();
  }

  /// The landmarks under review ({name: [x, y, z]}, the scan's units), drawn over the scan: the
  /// selected one yellow, those the clinician placed green, the network's red.
  setLandmarks(points, { selected = null, clinician = {} } = {}) {
    if (!this.renderer || !this.parts.scan) return;
    if (this.parts.landmarks) {
      this.pivot.remove(this.parts.landmarks);
      this.parts.landmarks.traverse(o => { if (o.geometry) o.geometry.dispose(); if (o.material) o.material.dispose(); });
    }
    const marks = new THREE.Group();
    const g = this.parts.scan.geometry;
    if (!g.boundingSphere) g.computeBoundingSphere();
    const radius = g.boundingSphere.radius;
    for (const [name, p] of Object.entries(points)) {
      const colour = name === selected ? 0xf0c020 : clinician[name] ? 0x20a040 : 0xd01010;
      const s = new THREE.Mesh(new THREE.SphereGeometry(radius / (name === selected ? 45 : 60), 12, 8),
        new THREE.MeshLambertMaterial({ color: colour }));
      s.position.set(p[0], p[1], p[2]);
      s.name = name;
      marks.add(s);
    }
    marks.position.copy(this.parts.scan.position);
    this.parts.landmarks = marks;
    this.pivot.add(marks);
    this.apply();
  }

  ray(clientX, clientY) {
    const r = this.renderer.domElement.getBoundingClientRect();
    const ndc = new THREE.Vector2(((clientX - r.left) / r.width) * 2 - 1, -((clientY - r.top) / r.height) * 2 + 1);
    const caster = new THREE.Raycaster();
    caster.setFromCamera(ndc, this.camera);
    return caster;
  }

  /// The scan's point under the pointer (the scan's coordinates), or null.
  pick(clientX, clientY) {
    if (!this.parts.scan) return null;
    const hit = this.ray(clientX, clientY).intersectObject(this.parts.scan, false)[0];
    if (!hit) return null;
    const p = this.parts.scan.worldToLocal(hit.point.clone());
    return [p.x, p.y, p.z];
  }

  /// The landmark drawn under the pointer, or null.
  markerAt(clientX, clientY) {
    if (!this.parts.landmarks || !this.parts.landmarks.visible) return null;
    const hit = this.ray(clientX, clientY).intersectObjects(this.parts.landmarks.children, false)[0];
    return hit ? hit.object.name : null;
  }

  /// Where a point of the scan (its coordinates) shows on the page: [clientX, clientY].
  screenOf(p) {
    const r = this.renderer.domElement.getBoundingClientRect();
    const v = this.parts.scan.localToWorld(new THREE.Vector3(p[0], p[1], p[2])).project(this.camera);
    return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height];
  }

  /// Editing by pointer, as in dental CAD: a click on the scan (without dragging the view) calls
  /// onPlace(point); a landmark pressed and dragged slides over the surface, onMove(name, point),
  /// until it is let go, onMoved(name). The view turns as before everywhere else.
  enableEditing({ onPlace, onMove, onMoved }) {
    if (!this.renderer) return;
    const el = this.renderer.domElement;
    let down = null, dragging = null;
    // Capturing, so that a press on a landmark reaches this before the orbit controls.
    el.addEventListener('pointerdown', e => {
      down = e.button === 0 ? { x: e.clientX, y: e.clientY } : null;
      const name = e.button === 0 ? this.markerAt(e.clientX, e.clientY) : null;
      if (!name) return;
      dragging = name;
      e.stopImmediatePropagation();
      el.setPointerCapture(e.pointerId);
    }, { capture: true });
    el.addEventListener('pointermove', e => {
      if (!dragging) return;
      const p = this.pick(e.clientX, e.clientY);
      if (p) onMove(dragging, p);
    });
    el.addEventListener('pointerup', e => {
      if (dragging) {
        const name = dragging;
        dragging = null;
        down = null;
        onMoved(name);
        return;
      }
      if (down && Math.hypot(e.clientX - down.x, e.clientY - down.y) < 4) {
        const p = this.pick(e.clientX, e.clientY);
        if (p) onPlace(p);
      }
      down = null;
    });
  }

  /// Turns the scan into a view (row-major 3×3, e.g. the oral view), or back to its own axes.
  orient(m) {
    if (m) this.pivot.quaternion.setFromRotationMatrix(new THREE.Matrix4().set(
      m[0], m[1], m[2], 0, m[3], m[4], m[5], 0, m[6], m[7], m[8], 0, 0, 0, 0, 1));
    else this.pivot.quaternion.identity();
    this.draw();
  }

  set(options) {
    Object.assign(this.options, options);
    this.apply();
  }

  apply() {
    const o = this.options, p = this.parts;
    if (p.scan) p.scan.visible = o.scan;
    if (p.plate) {
      p.plate.visible = o.plate && !(o.fit && p.fit);
      p.plate.material.opacity = o.opacity;
      p.plate.material.depthWrite = o.opacity > 0.99;
    }
    if (p.fit) p.fit.visible = o.fit;
    if (p.landmarks) p.landmarks.visible = o.landmarks;
    this.draw();
  }

  draw() {
    if (this.renderer) this.renderer.render(this.scene, this.camera);
  }
}
