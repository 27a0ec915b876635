// fabgen report viewer: the folding motion on a 2D canvas, no libraries.
//
// Reads the JSON object #fabgen-data written by fabgen/export/html.py, its large arrays packed
// (fabgen/export/viewer_data.py: base64 of little-endian int32 or float64). Orthographic view,
// painter's algorithm (faces sorted by depth every frame), flat Lambert shading, front and
// back of each sheet in different colours, the input curve in red. One scale fits the whole
// motion; the view is centred on the current state. The one DOF is the crease
// fold angle: vertex positions are interpolated linearly between the two stored states
// around it, and are exactly a stored state at its angle. Toggles colour the creases
// mountain/valley and show the thick panels (each moved by its face's rigid motion); a button
// saves the state on the slider as binary STL (mm).
(function () {
  "use strict";

  const AMBIENT = 0.45;
  const LIGHT = normalize([-0.35, 0.55, 0.76]); // camera space: x right, y up, z to the viewer
  const SNAP_DEG = 0.15;                 // slider values this close to a stored state snap to it
  const PLAY_DEG_PER_S = 45;
  const MARGIN = 0.07;                   // free border of the view, share of width and height
  const CREASE = { "1": "#1f77b4", "-1": "#d62728" }; // valley, mountain: as the crease SVG
  // the 6 sides of a thick panel, outward: fabgen/fabrication/panels.py HEX_TRIANGLES as quads
  const HEX_QUADS = [[0, 1, 2, 3], [4, 7, 6, 5], [0, 4, 5, 1], [1, 5, 6, 2], [2, 6, 7, 3],
    [3, 7, 4, 0]];

  const data = JSON.parse(document.getElementById("fabgen-data").textContent);
  // a packed block {data, packed, scale, shape}: its values (element / scale), flat
  function unpack(b) {
    const bin = atob(b.data), bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    const dv = new DataView(bytes.buffer), f8 = b.packed === "f8", size = f8 ? 8 : 4;
    const n = bytes.length / size, ints = !f8 && b.scale === 1;
    const out = ints ? new Int32Array(n) : new Float64Array(n);
    for (let i = 0; i < n; i++) {
      const v = f8 ? dv.getFloat64(8 * i, true) : dv.getInt32(4 * i, true);
      out[i] = ints ? v : v / b.scale; // k / 1e4: the double nearest the decimal, as JSON's
    }
    return out;
  }
  // a packed block of shape (r, w) as r views of w values each
  function rows(b) {
    const flat = unpack(b), w = b.shape[1];
    return Array.from({ length: b.shape[0] }, (_, i) => flat.subarray(w * i, w * (i + 1)));
  }
  // the colours: fabgen/palette.py, as html.py puts them in the data
  const PALETTE = data.palette.sheets;
  const BACK_MIX = data.palette.backMix, BACK_SHARE = data.palette.backShare;
  const HIT = data.palette.collision;   // colliding panels
  const CURVE = `rgb(${data.palette.curve.join(",")})`;
  const BACKGROUND = `rgb(${data.palette.background.join(",")})`;
  const $ = (id) => document.getElementById(id);
  const canvas = $("fg-canvas"), ctx = canvas.getContext("2d");
  const slider = $("fg-slider"), readout = $("fg-readout"), playBtn = $("fg-play");

  const angles = data.angles, nv = data.vertexCount, faces = rows(data.faces);
  const sheet = unpack(data.sheet);
  const lo = angles[0], hi = angles[angles.length - 1];
  const states = rows(data.states);
  const curves = data.curve ? rows(data.curve) : null;
  const pos = new Float64Array(nv * 3);
  const cpos = curves ? new Float64Array(curves[0].length) : null;
  const sweep = data.interference;
  const pairs = sweep ? unpack(sweep.pairs) : null; // [state, face a, face b] flat
  const creases = rows(data.creases);
  const panels = data.panels
    ? preparePanels({ cp: unpack(data.panels.cp), corners: unpack(data.panels.corners) })
    : null;
  let showCreases = false, showThick = false;

  let angle = data.designedAngle;
  let rot = data.view.rotation.map((r) => r.slice());
  let zoom = 1, panX = 0, panY = 0;
  let playing = false, playDir = 1, lastT = 0;

  function normalize(v) {
    const n = Math.hypot(v[0], v[1], v[2]) || 1;
    return [v[0] / n, v[1] / n, v[2] / n];
  }

  // --- thick panels: corners in crease-pattern coordinates, moved with their face ---
  // A face's frame: its centroid and an orthonormal basis (a diagonal, the in-plane normal to
  // it, the face normal). A corner keeps its coordinates in its face's frame, which is the
  // face's rigid motion from the crease pattern to the state shown.
  function frameOf(src, f) {
    const o = [0, 0, 0], nrm = [0, 0, 0], m = f.length;
    for (let k = 0; k < m; k++) {
      const a = 3 * f[k], b = 3 * f[(k + 1) % m];
      for (let c = 0; c < 3; c++) o[c] += src[a + c] / m;
      nrm[0] += src[a + 1] * src[b + 2] - src[a + 2] * src[b + 1];
      nrm[1] += src[a + 2] * src[b] - src[a] * src[b + 2];
      nrm[2] += src[a] * src[b + 1] - src[a + 1] * src[b];
    }
    const e3 = normalize(nrm), a = 3 * f[0], c2 = 3 * f[Math.floor(m / 2)];
    const d = [src[c2] - src[a], src[c2 + 1] - src[a + 1], src[c2 + 2] - src[a + 2]];
    const e2 = normalize(cross(e3, d));
    return { o, e: [cross(e2, e3), e2, e3] };
  }

  function cross(u, v) {
    return [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
  }

  function preparePanels(p) {
    const cp = new Float64Array(nv * 3);
    for (let v = 0; v < nv; v++) { cp[3 * v] = p.cp[2 * v]; cp[3 * v + 1] = p.cp[2 * v + 1]; }
    const local = new Float64Array(faces.length * 24); // corners in their face's frame
    faces.forEach((f, fi) => {
      const { o, e } = frameOf(cp, f);
      for (let k = 0; k < 8; k++) {
        const q = 24 * fi + 3 * k;
        const x = [p.corners[q] - o[0], p.corners[q + 1] - o[1], p.corners[q + 2] - o[2]];
        for (let c = 0; c < 3; c++) local[q + c] = x[0] * e[c][0] + x[1] * e[c][1] + x[2] * e[c][2];
      }
    });
    return { local, corners: new Float64Array(faces.length * 24) };
  }

  function placePanels() { // panels.corners <- the corners in the state of `pos`
    faces.forEach((f, fi) => {
      const { o, e } = frameOf(pos, f);
      for (let k = 0; k < 8; k++) {
        const q = 24 * fi + 3 * k, l = panels.local;
        for (let c = 0; c < 3; c++) {
          panels.corners[q + c] = o[c] + l[q] * e[0][c] + l[q + 1] * e[1][c] + l[q + 2] * e[2][c];
        }
      }
    });
  }

  function faceColor(sheet, back) {
    const c = PALETTE[sheet % PALETTE.length];
    return back ? c.map((a, i) => a * (1 - BACK_SHARE) + BACK_MIX[i] * BACK_SHARE) : c;
  }

  // the stored states around a fold angle: [i, j, t] with angle = (1 - t) a_i + t a_j
  function bracket(deg) {
    if (deg <= lo) return [0, 0, 0];
    if (deg >= hi) return [angles.length - 1, angles.length - 1, 0];
    let i = 0;
    while (angles[i + 1] < deg) i++;
    if (angles[i + 1] === deg) return [i + 1, i + 1, 0];
    if (angles[i] === deg) return [i, i, 0];
    return [i, i + 1, (deg - angles[i]) / (angles[i + 1] - angles[i])];
  }

  function lerpInto(out, a, b, t) {
    if (t === 0) { out.set(a); return; }
    for (let k = 0; k < out.length; k++) out[k] = a[k] + (b[k] - a[k]) * t;
  }

  // faces to highlight: the colliding pairs of the swept state nearest the current angle
  function hitFaces() {
    const hit = new Set();
    if (!sweep || !sweep.statesDeg.length) return { hit, k: -1 };
    let k = 0;
    sweep.statesDeg.forEach((a, i) => {
      if (Math.abs(a - angle) < Math.abs(sweep.statesDeg[k] - angle)) k = i;
    });
    for (let q = 0; q < pairs.length; q += 3) {
      if (pairs[q] === k) { hit.add(pairs[q + 1]); hit.add(pairs[q + 2]); }
    }
    return { hit, k };
  }

  function render() {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.round(canvas.clientWidth * dpr), h = Math.round(canvas.clientHeight * dpr);
    if (w === 0 || h === 0) return;
    if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
    const [i, j, t] = bracket(angle);
    lerpInto(pos, states[i], states[j], t);
    if (curves) lerpInto(cpos, curves[i], curves[j], t);
    const thick = showThick && panels;
    if (thick) placePanels();

    const c0 = data.view.centers[i], c1 = data.view.centers[j];
    const c = c0.map((x, k) => x + (c1[k] - x) * t); // the view follows the structure
    const [hx, hy] = data.view.half;
    const scale = zoom * Math.min(w * (1 - 2 * MARGIN) / (2 * hx), h * (1 - 2 * MARGIN) / (2 * hy));
    const cx = w / 2 + panX * dpr, cy = h / 2 + panY * dpr;
    const project = (src, n) => {
      const out = new Float64Array(n * 3);
      for (let v = 0; v < n; v++) {
        const x = src[3 * v] - c[0], y = src[3 * v + 1] - c[1], z = src[3 * v + 2] - c[2];
        out[3 * v] = rot[0][0] * x + rot[0][1] * y + rot[0][2] * z;
        out[3 * v + 1] = rot[1][0] * x + rot[1][1] * y + rot[1][2] * z;
        out[3 * v + 2] = rot[2][0] * x + rot[2][1] * y + rot[2][2] * z;
      }
      return out;
    };
    const p = project(pos, nv);
    const sx = (v) => cx + scale * p[3 * v], sy = (v) => cy - scale * p[3 * v + 1];
    const pp = thick ? project(panels.corners, faces.length * 8) : null;

    // items: faces and curve segments, drawn far to near
    const { hit, k: hitState } = hitFaces();
    const items = [];
    const polygon = (src, ids, fi) => { // a face or a panel's side, with its depth and normal
      let nx = 0, ny = 0, nz = 0, depth = 0;
      for (let m = 0; m < ids.length; m++) {
        const a = 3 * ids[m], b = 3 * ids[(m + 1) % ids.length];
        nx += src[a + 1] * src[b + 2] - src[a + 2] * src[b + 1];
        ny += src[a + 2] * src[b] - src[a] * src[b + 2];
        nz += src[a] * src[b + 1] - src[a + 1] * src[b];
        depth += src[a + 2];
      }
      items.push({ depth: depth / ids.length, face: fi, ids, src, n: normalize([nx, ny, nz]) });
    };
    faces.forEach((f, fi) => {
      if (!thick) { polygon(p, f, fi); return; }
      for (const q of HEX_QUADS) polygon(pp, q.map((k) => 8 * fi + k), fi);
    });
    if (showCreases) {
      const bias = 0.005 * Math.max(...data.view.half);
      creases.forEach(([a, b, s]) => items.push({
        depth: (p[3 * a + 2] + p[3 * b + 2]) / 2 + bias, crease: [a, b], color: CREASE[s],
      }));
    }
    let curveCam = null;
    if (curves) {
      curveCam = project(cpos, cpos.length / 3);
      const bias = 0.01 * Math.max(...data.view.half);
      for (let s = 0; s + 1 < curveCam.length / 3; s++) {
        items.push({ depth: (curveCam[3 * s + 2] + curveCam[3 * s + 5]) / 2 + bias, seg: s });
      }
    }
    items.sort((a, b) => a.depth - b.depth);

    ctx.fillStyle = BACKGROUND;
    ctx.fillRect(0, 0, w, h);
    ctx.lineJoin = "round";
    ctx.lineCap = "round";
    for (const it of items) {
      if (it.crease) {
        ctx.strokeStyle = it.color;
        ctx.lineWidth = 2.4 * dpr;
        ctx.beginPath();
        ctx.moveTo(sx(it.crease[0]), sy(it.crease[0]));
        ctx.lineTo(sx(it.crease[1]), sy(it.crease[1]));
        ctx.stroke();
        continue;
      }
      if (it.seg !== undefined) {
        const s = it.seg;
        ctx.strokeStyle = CURVE;
        ctx.lineWidth = 2.6 * dpr;
        ctx.beginPath();
        ctx.moveTo(cx + scale * curveCam[3 * s], cy - scale * curveCam[3 * s + 1]);
        ctx.lineTo(cx + scale * curveCam[3 * s + 3], cy - scale * curveCam[3 * s + 4]);
        ctx.stroke();
        continue;
      }
      const f = it.ids, q = it.src, back = it.n[2] < 0;
      const n = back ? it.n.map((x) => -x) : it.n;
      const lit = AMBIENT + (1 - AMBIENT) * Math.max(0, n[0] * LIGHT[0] + n[1] * LIGHT[1] +
        n[2] * LIGHT[2]);
      const base = hit.has(it.face) ? HIT : faceColor(sheet[it.face] || 0, back);
      const rgb = base.map((x) => Math.round(Math.min(255, x * lit)));
      ctx.beginPath();
      ctx.moveTo(cx + scale * q[3 * f[0]], cy - scale * q[3 * f[0] + 1]);
      for (let m = 1; m < f.length; m++) {
        ctx.lineTo(cx + scale * q[3 * f[m]], cy - scale * q[3 * f[m] + 1]);
      }
      ctx.closePath();
      ctx.fillStyle = `rgb(${rgb[0]},${rgb[1]},${rgb[2]})`;
      ctx.fill();
      ctx.strokeStyle = `rgb(${rgb.map((x) => Math.round(x * 0.62)).join(",")})`;
      ctx.lineWidth = 0.8 * dpr;
      ctx.stroke();
    }
    if (curveCam) { // the whole curve, faintly, so its hidden parts still show
      ctx.save();
      ctx.globalAlpha = 0.45;
      ctx.strokeStyle = CURVE;
      ctx.lineWidth = 1.2 * dpr;
      ctx.setLineDash([4 * dpr, 3 * dpr]);
      ctx.beginPath();
      for (let s = 0; s < curveCam.length / 3; s++) {
        const x = cx + scale * curveCam[3 * s], y = cy - scale * curveCam[3 * s + 1];
        if (s === 0) ctx.moveTo(x, y); else ctx.lineTo(x, y);
      }
      ctx.stroke();
      ctx.restore();
    }
    drawAxes(w, h, dpr);
    updateReadout(i, j, t, hit.size, hitState);
  }

  function drawAxes(w, h, dpr) { // x y z of the model, bottom right
    const ox = w - 34 * dpr, oy = h - 34 * dpr, len = 20 * dpr;
    const names = ["x", "y", "z"], colors = ["#c0392b", "#27ae60", "#2c6fbb"];
    ctx.font = `${11 * dpr}px system-ui, sans-serif`;
    ctx.textAlign = "center";
    ctx.textBaseline = "middle";
    ctx.lineWidth = 1.5 * dpr;
    [0, 1, 2].sort((a, b) => rot[2][a] - rot[2][b]).forEach((a) => {
      const ex = ox + len * rot[0][a], ey = oy - len * rot[1][a];
      ctx.strokeStyle = colors[a];
      ctx.beginPath(); ctx.moveTo(ox, oy); ctx.lineTo(ex, ey); ctx.stroke();
      ctx.fillStyle = colors[a];
      if (Math.hypot(rot[0][a], rot[1][a]) > 0.3) ctx.fillText(names[a], ox + 1.45 * len * rot[0][a], oy - 1.45 * len * rot[1][a]);
    });
  }

  function updateReadout(i, j, t, nHit, hitState) {
    let where;
    if (i === j) {
      where = i === data.designedIndex ? "designed state" : `stored state ${i + 1} of ${angles.length}`;
    } else {
      where = `between stored states ${i + 1} and ${j + 1}`;
    }
    let html = `<b>${angle.toFixed(1)}°</b> crease fold angle · ${where}`;
    if (sweep && hitState >= 0) {
      const cl = sweep.minClearanceMm[hitState];
      const near = `${sweep.statesDeg[hitState].toFixed(1)}°`;
      if (nHit) html += `<br><span class="fg-hit">panels collide (swept state ${near})</span>`;
      else if (cl !== null && cl !== undefined) {
        html += `<br>min clearance ${cl.toFixed(2)} mm (swept state ${near})`;
      }
    }
    readout.innerHTML = html;
    const cursor = $("fg-plot-cursor"), plot = $("fg-clearance");
    if (cursor && plot) {
      const a0 = +plot.dataset.a0, a1 = +plot.dataset.a1;
      const x0 = +plot.dataset.x0, x1 = +plot.dataset.x1;
      const x = x0 + (angle - a0) / (a1 - a0) * (x1 - x0);
      cursor.setAttribute("x1", x);
      cursor.setAttribute("x2", x);
    }
  }

  function setFoldAngle(deg) {
    deg = Math.min(hi, Math.max(lo, +deg));
    if (!Number.isFinite(deg)) return angle;
    angle = deg;
    slider.value = String(deg);
    render();
    return angle;
  }

  function snapped(deg) {
    let best = deg;
    for (const a of angles) if (Math.abs(a - deg) <= SNAP_DEG) best = a;
    return best;
  }

  // --- marks under the slider: stored states, designed state, collisions ---
  function pct(deg) { return ((deg - lo) / (hi - lo)) * 100; }
  function mark(cls, left, width, text) {
    const el = document.createElement("span");
    el.className = cls;
    el.style.left = `${left}%`;
    if (width !== undefined) el.style.width = `${width}%`;
    if (text) el.textContent = text;
    $("fg-marks").appendChild(el);
    return el;
  }
  mark("fg-base", 0);
  angles.forEach((a) => mark("fg-tick", pct(a)));
  if (sweep) {
    const sd = sweep.statesDeg;
    if (sweep.freeRangeDeg) {
      const [a, b] = sweep.freeRangeDeg.map((x) => Math.min(hi, Math.max(lo, x)));
      mark("fg-free-band", pct(a), pct(b) - pct(a)).title = "collision-free range";
    }
    for (const k of sweep.collidingStates) {
      const a = Math.max(lo, k > 0 ? (sd[k - 1] + sd[k]) / 2 : sd[k] - 0.5);
      const b = Math.min(hi, k + 1 < sd.length ? (sd[k] + sd[k + 1]) / 2 : sd[k] + 0.5);
      if (b > a) mark("fg-hit-band", pct(a), pct(b) - pct(a)).title = "panels collide";
    }
  }
  mark("fg-dmark", pct(data.designedAngle), undefined,
    `designed ${data.designedAngle.toFixed(1)}°`);
  mark("fg-alabel", 0, undefined, `${lo.toFixed(0)}°`);
  mark("fg-alabel", 100, undefined, `${hi.toFixed(0)}°`);

  // --- controls ---
  function stop() { playing = false; playBtn.textContent = "▶ Play"; }
  slider.addEventListener("input", () => { stop(); setFoldAngle(snapped(+slider.value)); });
  $("fg-designed").addEventListener("click", () => { stop(); setFoldAngle(data.designedAngle); });
  $("fg-prev").addEventListener("click", () => {
    stop();
    const below = angles.filter((a) => a < angle - 1e-9);
    setFoldAngle(below.length ? below[below.length - 1] : lo);
  });
  $("fg-next").addEventListener("click", () => {
    stop();
    const above = angles.filter((a) => a > angle + 1e-9);
    setFoldAngle(above.length ? above[0] : hi);
  });
  playBtn.addEventListener("click", () => {
    if (playing) { stop(); return; }
    playing = true;
    playBtn.textContent = "❚❚ Pause";
    if (angle >= hi) playDir = -1;
    if (angle <= lo) playDir = 1;
    lastT = performance.now();
    requestAnimationFrame(step);
  });
  function step(now) {
    if (!playing) return;
    let a = angle + playDir * PLAY_DEG_PER_S * Math.min(0.1, (now - lastT) / 1000);
    lastT = now;
    if (a >= hi) { a = hi; playDir = -1; }
    if (a <= lo) { a = lo; playDir = 1; }
    setFoldAngle(a);
    requestAnimationFrame(step);
  }

  // --- orbit (drag), pan (shift or right drag), zoom (wheel), reset (double-click) ---
  function turn(ax, ay) { // rotate the model about the screen's y axis by ax, x axis by ay
    const ca = Math.cos(ax), sa = Math.sin(ax), cb = Math.cos(ay), sb = Math.sin(ay);
    const r0 = rot[0], r1 = rot[1], r2 = rot[2];
    const n0 = r0.map((v, k) => ca * v + sa * r2[k]);
    const n2 = r0.map((v, k) => -sa * v + ca * r2[k]);
    const m1 = r1.map((v, k) => cb * v - sb * n2[k]);
    const m2 = r1.map((v, k) => sb * v + cb * n2[k]);
    rot = [normalize(n0), normalize(m1), normalize(m2)];
  }
  let drag = null;
  canvas.addEventListener("pointerdown", (e) => {
    drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2 };
    canvas.setPointerCapture(e.pointerId);
  });
  canvas.addEventListener("pointermove", (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX; drag.y = e.clientY;
    if (drag.pan) { panX += dx; panY += dy; } else turn(dx * 0.01, dy * 0.01);
    render();
  });
  const endDrag = () => { drag = null; };
  canvas.addEventListener("pointerup", endDrag);
  canvas.addEventListener("pointercancel", endDrag);
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    const f = Math.exp(-e.deltaY * 0.0015);
    const z = Math.min(30, Math.max(0.2, zoom * f));
    const r = canvas.getBoundingClientRect();
    const mx = e.clientX - r.left - r.width / 2, my = e.clientY - r.top - r.height / 2;
    panX = mx + (panX - mx) * (z / zoom);
    panY = my + (panY - my) * (z / zoom);
    zoom = z;
    render();
  }, { passive: false });
  canvas.addEventListener("dblclick", () => {
    rot = data.view.rotation.map((r) => r.slice());
    zoom = 1; panX = 0; panY = 0;
    render();
  });
  // --- STL of the state shown: binary, little-endian, mm ---
  function stlBytes() {
    const [i, j, t] = bracket(angle);
    lerpInto(pos, states[i], states[j], t);
    const tris = []; // [src, a, b, c] vertex ids
    if (showThick && panels) {
      placePanels();
      faces.forEach((f, fi) => {
        for (const q of HEX_QUADS) {
          tris.push([panels.corners, 8 * fi + q[0], 8 * fi + q[1], 8 * fi + q[2]]);
          tris.push([panels.corners, 8 * fi + q[0], 8 * fi + q[2], 8 * fi + q[3]]);
        }
      });
    } else {
      for (const f of faces) {
        for (let m = 1; m + 1 < f.length; m++) tris.push([pos, f[0], f[m], f[m + 1]]);
      }
    }
    const buf = new ArrayBuffer(84 + 50 * tris.length), dv = new DataView(buf);
    const head = `fabgen ${data.name} at ${angle.toFixed(2)} deg, mm`.slice(0, 80);
    for (let k = 0; k < head.length; k++) dv.setUint8(k, head.charCodeAt(k) & 0x7f);
    dv.setUint32(80, tris.length, true);
    tris.forEach(([src, a, b, c], n) => {
      const v = [a, b, c].map((id) => [src[3 * id], src[3 * id + 1], src[3 * id + 2]]);
      const d1 = v[1].map((x, k) => x - v[0][k]), d2 = v[2].map((x, k) => x - v[0][k]);
      const off = 84 + 50 * n, vals = [...normalize(cross(d1, d2)), ...v[0], ...v[1], ...v[2]];
      vals.forEach((x, k) => dv.setFloat32(off + 4 * k, x, true));
    });
    return buf;
  }

  function saveStl() {
    const blob = new Blob([stlBytes()], { type: "model/stl" });
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    const kind = showThick && panels ? "_thick" : "";
    a.download = `${data.name || "fabgen"}_${angle.toFixed(1)}deg${kind}.stl`;
    document.body.appendChild(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 1000);
  }

  const mvBox = $("fg-mv"), thickBox = $("fg-thick"), stlBtn = $("fg-stl");
  if (mvBox) mvBox.addEventListener("change", () => { showCreases = mvBox.checked; render(); });
  if (thickBox) {
    thickBox.disabled = !panels;
    thickBox.addEventListener("change", () => { showThick = thickBox.checked && !!panels; render(); });
  }
  if (stlBtn) stlBtn.addEventListener("click", saveStl);

  if (window.ResizeObserver) new ResizeObserver(() => render()).observe(canvas);
  else window.addEventListener("resize", render);

  setFoldAngle(angle);
  window.fabgen = {
    setFoldAngle,
    foldAngle: () => angle,
    statesCount: angles.length,
    designedAngle: data.designedAngle,
    hasPanels: !!panels,
    ready: true,
  };
  document.body.dataset.ready = "1";
})();
