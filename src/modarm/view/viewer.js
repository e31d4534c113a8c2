// modarm's 3-D view: a small renderer on a 2-D canvas (no library, no network).
//
// The page holds the scenes as JSON (<script id="modarm-data">, written by
// modarm.view). A scene gives the robot's model on its D-H frames (anchors and body shapes)
// and, per posture, the D-H frames modarm computed; this file only composes
// frame * local, turns shapes into polygons, and draws them far to near (painter's
// algorithm) through a perspective camera that orbits a target point.
//
// Frames and poses are 12 numbers: the top three rows of a 4x4 matrix, row-major.
// Coordinates are the task's world frame, z up.
"use strict";

(function () {
  const DATA = JSON.parse(document.getElementById("modarm-data").textContent);

  // ------------------------------------------------------------------ small maths
  const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const mul = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
    a[0] * b[1] - a[1] * b[0]];
  const norm = (a) => Math.sqrt(dot(a, a));
  const unit = (a) => { const l = norm(a) || 1; return [a[0] / l, a[1] / l, a[2] / l]; };

  // a 12-number pose applied to a point, its rotation to a direction, and composition
  function apply(M, p) {
    return [M[0] * p[0] + M[1] * p[1] + M[2] * p[2] + M[3],
      M[4] * p[0] + M[5] * p[1] + M[6] * p[2] + M[7],
      M[8] * p[0] + M[9] * p[1] + M[10] * p[2] + M[11]];
  }
  function rotate(M, d) {
    return [M[0] * d[0] + M[1] * d[1] + M[2] * d[2], M[4] * d[0] + M[5] * d[1] + M[6] * d[2],
      M[8] * d[0] + M[9] * d[1] + M[10] * d[2]];
  }
  function compose(A, B) {
    const C = new Array(12);
    for (let i = 0; i < 3; i++) {
      for (let j = 0; j < 4; j++) {
        C[4 * i + j] = A[4 * i] * B[j] + A[4 * i + 1] * B[4 + j] + A[4 * i + 2] * B[8 + j] +
          (j === 3 ? A[4 * i + 3] : 0);
      }
    }
    return C;
  }
  const IDENTITY = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0];
  const column = (M, c) => [M[c], M[4 + c], M[8 + c]];
  const frameOf = (F, k) => (k < 0 ? IDENTITY : F.slice(12 * k, 12 * k + 12));
  const point3 = (flat, k) => [flat[3 * k], flat[3 * k + 1], flat[3 * k + 2]];

  // ------------------------------------------------------------------ colours
  const COLOR = {
    link: [47, 75, 170],        // the robot's links (tubes): a blue nothing else uses
    body: [47, 75, 170],
    joint: [242, 169, 0],
    frozen: [214, 39, 40],
    obstacle: [150, 150, 150],
    mesh: [165, 160, 150],
    target: [90, 90, 90],
    ftws: [44, 160, 44],
    boundary: [11, 61, 145],
    path: [140, 86, 75],
  };
  const rgba = (c, a, k) => `rgba(${Math.round(c[0] * k)},${Math.round(c[1] * k)},` +
    `${Math.round(c[2] * k)},${a})`;

  // ------------------------------------------------------------------ shapes to polygons
  // Each item: {p: [points], c: colour, a: alpha, line: width (segments), label: text}
  function polyBox(out, M, h, c, a) {
    const s = [[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
      [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]];
    const v = s.map((q) => apply(M, [q[0] * h[0], q[1] * h[1], q[2] * h[2]]));
    for (const f of [[0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6], [1, 2, 6, 5],
      [0, 3, 7, 4]]) {
      out.push({ p: f.map((i) => v[i]), c, a });
    }
  }

  function ring(center, x, y, r, n) {
    const pts = [];
    for (let i = 0; i < n; i++) {
      const t = 2 * Math.PI * i / n;
      pts.push(add(center, add(mul(x, r * Math.cos(t)), mul(y, r * Math.sin(t)))));
    }
    return pts;
  }

  function basisAround(z) {
    const x = unit(cross(z, Math.abs(z[0]) < 0.9 ? [1, 0, 0] : [0, 1, 0]));
    return [x, cross(z, x)];
  }

  // a cylinder around the segment a-b; caps when asked
  function polyTube(out, a, b, r, c, al, n, caps) {
    const L = norm(sub(b, a));
    if (!(L > 0) || !(r > 0)) return;
    const z = mul(sub(b, a), 1 / L);
    const [x, y] = basisAround(z);
    const ra = ring(a, x, y, r, n);
    const rb = ring(b, x, y, r, n);
    for (let i = 0; i < n; i++) {
      const j = (i + 1) % n;
      out.push({ p: [ra[i], ra[j], rb[j], rb[i]], c, a: al });
    }
    if (caps) {
      out.push({ p: ra.slice().reverse(), c, a: al });
      out.push({ p: rb, c, a: al });
    }
  }

  function polySphere(out, center, r, c, al, n) {
    const m = Math.max(3, Math.round(n / 2));
    const P = (i, j) => {
      const th = Math.PI * i / m; const ph = 2 * Math.PI * j / n;
      return [center[0] + r * Math.sin(th) * Math.cos(ph),
        center[1] + r * Math.sin(th) * Math.sin(ph), center[2] + r * Math.cos(th)];
    };
    for (let i = 0; i < m; i++) {
      for (let j = 0; j < n; j++) {
        const q = [P(i, j), P(i, j + 1), P(i + 1, j + 1), P(i + 1, j)];
        out.push({ p: i === 0 ? [q[0], q[2], q[3]] : (i === m - 1 ? q.slice(0, 3) : q),
          c, a: al });
      }
    }
  }

  function polyTriangles(out, M, v, idx, c, al) {
    const w = [];
    for (let k = 0; k < v.length / 3; k++) w.push(apply(M, point3(v, k)));
    for (let k = 0; k < idx.length; k += 3) {
      out.push({ p: [w[idx[k]], w[idx[k + 1]], w[idx[k + 2]]], c, a: al });
    }
  }

  // one primitive of modarm.view.scene: world pose from the frames F (-1: the world)
  function polyPrim(out, prim, F, c, al) {
    const W = prim.T ? compose(frameOf(F, prim.f), prim.T) : null;
    if (prim.t === "box") polyBox(out, W, prim.h, c, al);
    else if (prim.t === "sph") polySphere(out, column(W, 3), prim.r, c, al, 14);
    else if (prim.t === "cyl") {
      const z = column(W, 2); const o = column(W, 3);
      polyTube(out, sub(o, mul(z, prim.hh)), add(o, mul(z, prim.hh)), prim.r, c, al, 20, true);
    } else if (prim.t === "cap") {
      const a = apply(frameOf(F, prim.f), prim.a);
      const b = apply(frameOf(F, prim.fb), prim.b);
      polyTube(out, a, b, prim.r, c, al, 14, false);
      polySphere(out, a, prim.r, c, al, 10);
      polySphere(out, b, prim.r, c, al, 10);
    } else if (prim.t === "tri") polyTriangles(out, W, prim.v, prim.i, c, al);
  }

  function segment(out, a, b, c, width, al) {
    out.push({ p: [a, b], c, a: al === undefined ? 1 : al, line: width });
  }

  function triad(out, M, len, width) {
    const o = column(M, 3);
    const cols = [[214, 39, 40], [44, 160, 44], [31, 119, 180]];
    for (let k = 0; k < 3; k++) segment(out, o, add(o, mul(column(M, k), len)), cols[k], width);
  }

  // ------------------------------------------------------------------ the robot
  // D-H frames F (flat, (n+1)*12) -> polygons of links, bodies, joints, tool frame
  function robotItems(out, labels, scene, F, opts) {
    const R = scene.robot;
    const S = sceneSize(scene);
    const skel = [];
    for (let k = 0; k < R.skeleton.frame.length; k++) {
      skel.push(apply(frameOf(F, R.skeleton.frame[k]), point3(R.skeleton.local, k)));
    }
    const hasBodies = R.bodies.length > 0;
    const r = R.radius || 0.012 * S;
    const linkAlpha = hasBodies ? 0.9 : 1.0;
    if (hasBodies) {
      for (const prim of R.bodies) polyPrim(out, prim, F, COLOR.body, 0.55);
      for (let k = 0; k + 1 < skel.length; k++) {   // the skeleton inside, thin
        segment(out, skel[k], skel[k + 1], COLOR.link, 2.5, linkAlpha);
      }
    } else {
      for (let k = 0; k + 1 < skel.length; k++) {
        polyTube(out, skel[k], skel[k + 1], r, COLOR.link, linkAlpha, 10, false);
      }
      for (const p of skel) polySphere(out, p, r, COLOR.link, linkAlpha, 8);
    }
    // joints: short cylinders along their axes (z of frame i for joint i + 1), numbered
    const rj = Math.max(1.7 * r, 0.018 * S);
    for (let i = 0; i < R.n; i++) {
      const Fi = frameOf(F, R.joints.frame[i]);
      const p = apply(Fi, point3(R.joints.local, i));
      const z = column(Fi, 2);
      const frozen = opts.frozen === i + 1;
      const col = frozen ? COLOR.frozen : COLOR.joint;
      if (R.prismatic[i]) polyBox(out, [...basisMatrix(z, p)], [rj, rj, rj], col, 1);
      else polyTube(out, sub(p, mul(z, rj)), add(p, mul(z, rj)), rj, col, 1, 14, true);
      labels.push({ at: p, text: String(i + 1), frozen });
    }
    const base = column(frameOf(F, 0), 3);
    polyBox(out, [1, 0, 0, base[0], 0, 1, 0, base[1], 0, 0, 1, base[2]],
      [rj * 1.2, rj * 1.2, rj * 0.6], [40, 40, 40], 1);
    const tool = compose(frameOf(F, R.n), R.tool);
    triad(out, tool, 0.08 * S, 3);
  }

  function basisMatrix(z, p) {
    const [x, y] = basisAround(z);
    return [x[0], y[0], z[0], p[0], x[1], y[1], z[1], p[1], x[2], y[2], z[2], p[2]];
  }

  function sceneSize(scene) {
    const [lo, hi] = scene.extent;
    return Math.max(norm(sub(hi, lo)), 1e-3);
  }

  // ------------------------------------------------------------------ camera
  const cam = { az: -0.6, el: 0.35, dist: 1, target: [0, 0, 0], fov: 0.75 };

  function resetCamera(scene) {
    const [lo, hi] = scene.extent;
    cam.target = mul(add(lo, hi), 0.5);
    cam.dist = 0.56 * sceneSize(scene) / Math.tan(cam.fov / 2);
    const v = scene.view || { az: -35, el: 20 };
    cam.az = v.az * Math.PI / 180;
    cam.el = v.el * Math.PI / 180;
  }

  function cameraBasis() {
    const eye = add(cam.target, mul([Math.cos(cam.el) * Math.cos(cam.az),
      Math.cos(cam.el) * Math.sin(cam.az), Math.sin(cam.el)], cam.dist));
    const f = unit(sub(cam.target, eye));
    const r = unit(cross(f, [0, 0, 1]));
    const u = cross(r, f);
    return { eye, f, r, u };
  }

  // ------------------------------------------------------------------ drawing
  const canvas = document.getElementById("view");
  const ctx = canvas.getContext("2d");

  function draw() {
    const dpr = window.devicePixelRatio || 1;
    const W = canvas.clientWidth; const H = canvas.clientHeight;
    if (canvas.width !== Math.round(W * dpr) || canvas.height !== Math.round(H * dpr)) {
      canvas.width = Math.round(W * dpr);
      canvas.height = Math.round(H * dpr);
    }
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.fillStyle = "#ffffff";
    ctx.fillRect(0, 0, W, H);
    const scene = DATA.scenes[state.scene];
    const items = []; const labels = [];
    buildItems(scene, items, labels);
    const B = cameraBasis();
    const focal = 0.5 * H / Math.tan(cam.fov / 2);
    const near = 1e-3 * cam.dist;
    const proj = (p) => {
      const v = sub(p, B.eye);
      const z = dot(v, B.f);
      return [W / 2 + focal * dot(v, B.r) / z, H / 2 - focal * dot(v, B.u) / z, z];
    };
    const drawn = [];
    for (const it of items) {
      const q = it.p.map(proj);
      if (q.some((s) => s[2] < near)) continue;
      let depth = 0;
      for (const s of q) depth += s[2];
      drawn.push({ it, q, depth: it.under ? Infinity : depth / q.length });
    }
    // far first: the painter's algorithm (the floor grid under everything)
    drawn.sort((a, b) => (b.depth === a.depth ? 0 : b.depth > a.depth ? 1 : -1));
    ctx.lineJoin = "round";
    for (const { it, q } of drawn) {
      ctx.beginPath();
      ctx.moveTo(q[0][0], q[0][1]);
      for (let k = 1; k < q.length; k++) ctx.lineTo(q[k][0], q[k][1]);
      if (it.line) {
        ctx.strokeStyle = rgba(it.c, it.a, 1);
        ctx.lineWidth = it.line;
        ctx.stroke();
        continue;
      }
      ctx.closePath();
      const P = it.p;
      const n = unit(cross(sub(P[1], P[0]), sub(P[2], P[0])));
      const k = 0.45 + 0.55 * Math.abs(dot(n, B.f));   // two-sided Lambert, light at the eye
      ctx.fillStyle = rgba(it.c, it.a, k);
      ctx.fill();
      if (it.a >= 0.99) {   // close the hairline gaps between opaque neighbours
        ctx.strokeStyle = ctx.fillStyle;
        ctx.lineWidth = 0.6;
        ctx.stroke();
      }
    }
    document.body.setAttribute("data-drawn", String(drawn.length));   // for tests
    ctx.font = "bold 13px sans-serif";
    ctx.textBaseline = "middle";
    for (const lb of labels) {
      const s = proj(lb.at);
      if (s[2] < near) continue;
      const x = s[0] + 9; const y = s[1] - 9;
      ctx.lineWidth = 3;
      ctx.strokeStyle = "rgba(255,255,255,0.9)";
      ctx.strokeText(lb.text, x, y);
      ctx.fillStyle = lb.frozen ? "#d62728" : (lb.target ? "#555555" : "#000000");
      ctx.fillText(lb.text, x, y);
    }
  }

  // a faint square grid on the floor (z = 0, or the scene's lowest z when above it)
  function floorGrid(items, scene) {
    const [lo, hi] = scene.extent;
    const z = lo[2] > 0 ? lo[2] : Math.min(0, hi[2]);
    const span = Math.max(hi[0] - lo[0], hi[1] - lo[1], 1e-3) * 1.2;
    const raw = span / 12;   // about a dozen lines: steps of 1, 2 or 5 times a power of 10
    const p10 = Math.pow(10, Math.floor(Math.log10(raw)));
    const step = p10 * (raw / p10 < 2 ? 1 : raw / p10 < 5 ? 2 : 5);
    const cx = 0.5 * (lo[0] + hi[0]); const cy = 0.5 * (lo[1] + hi[1]);
    const x0 = Math.floor((cx - span / 2) / step) * step;
    const y0 = Math.floor((cy - span / 2) / step) * step;
    const nx = Math.ceil(span / step) + 1;
    for (let k = 0; k <= nx; k++) {
      const x = x0 + k * step; const y = y0 + k * step;
      items.push({ p: [[x, y0, z], [x, y0 + nx * step, z]], c: [205, 205, 205], a: 1,
        line: 1, under: true });
      items.push({ p: [[x0, y, z], [x0 + nx * step, y, z]], c: [205, 205, 205], a: 1,
        line: 1, under: true });
    }
  }

  function buildItems(scene, items, labels) {
    const S = sceneSize(scene);
    floorGrid(items, scene);
    for (const prim of scene.obstacles) {
      polyPrim(items, prim, null, prim.mesh ? COLOR.mesh : COLOR.obstacle,
        prim.mesh ? 0.14 : 0.18);
      if (prim.t === "box") boxEdges(items, prim);
    }
    scene.targets.forEach((t, k) => {
      const hot = scene.kind === "design" && k + 1 === state.point;
      triad(items, t.T, (hot ? 0.09 : 0.05) * S, hot ? 3 : 1.5);
      labels.push({ at: column(t.T, 3), text: "P" + t.label, target: true });
    });
    if (scene.ftws) ftwsItems(items, scene);
    if (scene.trajectory) {
      const tr = scene.trajectory;
      const P = [];
      for (let k = 0; k < tr.path.length / 3; k++) P.push(point3(tr.path, k));
      for (let k = 0; k < P.length; k++) {
        segment(items, P[k], P[(k + 1) % P.length], COLOR.path, 2);
      }
      const samples = state.alternate && tr.alternate ? tr.alternate.samples : tr.samples;
      if (samples.length) {
        const i = Math.min(state.sample, samples.length - 1);
        robotItems(items, labels, scene, samples[i].F,
          { frozen: state.alternate && tr.alternate ? tr.alternate.joint : 0 });
      }
      return;
    }
    const F = currentFrames(scene);
    if (F) robotItems(items, labels, scene, F, { frozen: state.failure });
  }

  // the twelve edges of a box obstacle, so that its shape reads through its faint faces
  function boxEdges(items, prim) {
    const h = prim.h;
    const v = [];
    for (const sx of [-1, 1]) for (const sy of [-1, 1]) for (const sz of [-1, 1]) {
      v.push(apply(prim.T, [sx * h[0], sy * h[1], sz * h[2]]));
    }
    for (let i = 0; i < 8; i++) {
      for (const bit of [1, 2, 4]) {
        if (!(i & bit)) segment(items, v[i], v[i | bit], [110, 110, 110], 1, 0.6);
      }
    }
  }

  function ftwsItems(items, scene) {
    const fw = scene.ftws;
    const [iu, iv] = fw.axes;
    const du = 0.5 * fw.cell[0]; const dv = 0.5 * fw.cell[1];
    for (let k = 0; k < fw.inside.length / 3; k++) {
      const c = point3(fw.inside, k);
      const corner = (su, sv) => { const p = c.slice(); p[iu] += su * du; p[iv] += sv * dv; return p; };
      items.push({ p: [corner(-1, -1), corner(1, -1), corner(1, 1), corner(-1, 1)],
        c: COLOR.ftws, a: 0.55 });
    }
    const r = 0.25 * Math.min(fw.cell[0], fw.cell[1]);
    for (let k = 0; k < fw.boundary.length / 3; k++) {
      const c = point3(fw.boundary, k);
      const a = c.slice(); const b = c.slice();
      a[iu] -= r; b[iu] += r;
      segment(items, a, b, COLOR.boundary, 3);
    }
  }

  // the D-H frames shown: the design's posture, or the ROD posture of the failure chosen
  function currentFrames(scene) {
    if (scene.kind !== "design" && scene.kind !== "ftws") return null;
    if (scene.kind === "design" && state.failure) {
      const sw = scene.failures.find((s) => s.joint === state.failure);
      if (sw) return sw.F[state.value][state.point - 1];
    }
    const post = scene.postures.find((p) => p.point === state.point) || scene.postures[0];
    return post ? post.F : null;
  }

  // ------------------------------------------------------------------ state and controls
  const state = { scene: 0, point: 1, failure: 0, value: 0, sample: 0, alternate: false };
  const $ = (id) => document.getElementById(id);

  function option(sel, value, text) {
    const o = document.createElement("option");
    o.value = String(value);
    o.textContent = text;
    sel.appendChild(o);
  }

  function setupScene() {
    const scene = DATA.scenes[state.scene];
    $("title").textContent = scene.title;
    $("notes").textContent = scene.notes.join("; ");
    const design = scene.kind === "design";
    $("design-controls").hidden = !design;
    $("trajectory-controls").hidden = scene.kind !== "trajectory";
    if (design) {
      const ps = $("point");
      ps.textContent = "";
      for (const p of scene.postures) {
        option(ps, p.point, p.point === 0 ? "zero posture" : `task point ${p.point}`);
      }
      if (!scene.postures.some((p) => p.point === state.point) && scene.postures.length) {
        state.point = scene.postures[0].point;
      }
      ps.value = String(state.point);
      const fs = $("failure");
      fs.textContent = "";
      option(fs, 0, "none (the design's posture)");
      for (const s of scene.failures) option(fs, s.joint, `joint ${s.joint} frozen`);
      $("failure-row").hidden = scene.failures.length === 0;
      if (!scene.failures.some((s) => s.joint === state.failure)) state.failure = 0;
      fs.value = String(state.failure);
    }
    if (scene.kind === "trajectory") {
      const tr = scene.trajectory;
      $("alternate-row").hidden = !tr.alternate;
      if (!tr.alternate) state.alternate = false;
      $("alternate").checked = state.alternate;
    }
    updateControls();
  }

  function updateControls() {
    const scene = DATA.scenes[state.scene];
    if (scene.kind === "design") {
      const sw = scene.failures.find((s) => s.joint === state.failure);
      $("value-row").hidden = !sw;
      $("info").textContent = "";
      if (sw) {
        const sl = $("value");
        sl.max = String(sw.values.length - 1);
        state.value = Math.min(state.value, sw.values.length - 1);
        sl.value = String(state.value);
        const v = sw.values[state.value];
        const p = state.point - 1;
        const s = sw.score[state.value][p];
        const miss = sw.miss[state.value][p];
        const unitText = sw.prismatic ? "" : " deg";
        $("value-label").textContent = `joint ${sw.joint} frozen at ` +
          `${Number(v.toFixed(sw.prismatic ? 4 : 2))}${unitText}`;
        const obs = sw.obstacle[state.value][p] || 0;
        const off = `${fmt(miss)}, ${fmt(sw.angle_miss_deg[state.value][p])} deg`;
        let text = "no ROD posture";
        if (s === 0) {
          text = `survived: the ROD reaches task point ${state.point} (tool off by ${off})`;
        } else if (s !== null && s - obs <= 1e-9 * Math.max(1, s)) {
          text = `NOT survived: the ROD reaches task point ${state.point} (tool off by ` +
            `${off}) but ${sw.blocked} (depth ${fmt(obs)}; score ${fmt(s)})`;
        } else if (s !== null) {
          text = `NOT survived: the tool misses task point ${state.point} by ${off}` +
            (obs > 0 ? ` and the arm ${sw.blocked} (depth ${fmt(obs)})` : "") +
            ` (score ${fmt(s)})`;
        }
        $("info").textContent = text;
        $("info").className = s === 0 ? "ok" : "bad";
        drawStrip(sw, p);
      } else {
        const post = scene.postures.find((q) => q.point === state.point);
        $("info").textContent = post ? post.note : "";
        $("info").className = "";
      }
    } else if (scene.kind === "trajectory") {
      const tr = scene.trajectory;
      const samples = state.alternate && tr.alternate ? tr.alternate.samples : tr.samples;
      const sl = $("sample");
      sl.max = String(Math.max(0, samples.length - 1));
      state.sample = Math.min(state.sample, Math.max(0, samples.length - 1));
      sl.value = String(state.sample);
      $("sample-label").textContent = samples.length
        ? `sample ${state.sample + 1} of ${samples.length}` : "no trajectory";
      $("info").textContent = state.alternate && tr.alternate
        ? `joint ${tr.alternate.joint} frozen at ${fmt(tr.alternate.frozen_deg)} deg ` +
          `(sample ${tr.alternate.sample}); min sigma ${fmt(tr.alternate.min_sigma)}` : "";
      $("info").className = "";
    } else {
      $("info").textContent = "";
    }
    draw();
  }

  function fmt(x) {
    if (x === null || x === undefined) return "-";
    return Math.abs(x) >= 1e-3 || x === 0 ? Number(x).toPrecision(3) : Number(x).toExponential(1);
  }

  // a strip under the slider: each frozen value, green where the ROD survives, red not
  function drawStrip(sw, p) {
    const c = $("strip");
    const w = c.clientWidth || 200; const h = 10;
    c.width = w; c.height = h;
    const g = c.getContext("2d");
    const A = sw.values.length;
    for (let i = 0; i < A; i++) {
      const s = sw.score[i][p];
      g.fillStyle = s === 0 ? "#2ca02c" : "#d62728";
      g.fillRect(Math.floor(i * w / A), 0, Math.ceil(w / A), h);
    }
    g.fillStyle = "#000";
    g.fillRect(Math.floor((state.value + 0.5) * w / A) - 1, 0, 2, h);
  }

  // ------------------------------------------------------------------ wiring
  function wire() {
    const sc = $("scene");
    DATA.scenes.forEach((s, k) => option(sc, k, s.name));
    $("scene-row").hidden = DATA.scenes.length < 2;
    sc.addEventListener("change", () => {
      state.scene = Number(sc.value); state.failure = 0; state.value = 0; state.sample = 0;
      resetCamera(DATA.scenes[state.scene]); setupScene();
    });
    $("point").addEventListener("change", (e) => { state.point = Number(e.target.value); updateControls(); });
    $("failure").addEventListener("change", (e) => {
      state.failure = Number(e.target.value);
      const sw = DATA.scenes[state.scene].failures.find((s) => s.joint === state.failure);
      if (sw) state.value = nearestValue(sw, 0);
      updateControls();
    });
    $("value").addEventListener("input", (e) => { state.value = Number(e.target.value); updateControls(); });
    $("sample").addEventListener("input", (e) => { state.sample = Number(e.target.value); updateControls(); });
    $("alternate").addEventListener("change", (e) => { state.alternate = e.target.checked; updateControls(); });
    $("reset").addEventListener("click", () => { resetCamera(DATA.scenes[state.scene]); draw(); });
    let play = null;
    $("play").addEventListener("click", () => {
      if (play) { clearInterval(play); play = null; return; }
      play = setInterval(() => {
        const max = Number($("sample").max);
        state.sample = max > 0 ? (state.sample + 1) % (max + 1) : 0;
        updateControls();
      }, 40);
    });
    let drag = null;
    canvas.addEventListener("pointerdown", (e) => {
      drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2 };
      canvas.setPointerCapture(e.pointerId);
    });
    canvas.addEventListener("pointermove", (e) => {
      if (!drag) return;
      const dx = e.clientX - drag.x; const dy = e.clientY - drag.y;
      drag.x = e.clientX; drag.y = e.clientY;
      if (drag.pan) {
        const B = cameraBasis();
        const s = cam.dist * 2 * Math.tan(cam.fov / 2) / canvas.clientHeight;
        cam.target = add(cam.target, add(mul(B.r, -dx * s), mul(B.u, dy * s)));
      } else {
        cam.az -= dx * 0.01;
        cam.el = Math.max(-1.55, Math.min(1.55, cam.el + dy * 0.01));
      }
      draw();
    });
    canvas.addEventListener("pointerup", () => { drag = null; });
    canvas.addEventListener("contextmenu", (e) => e.preventDefault());
    canvas.addEventListener("wheel", (e) => {
      e.preventDefault();
      cam.dist *= Math.exp(0.001 * e.deltaY);
      draw();
    }, { passive: false });
    window.addEventListener("resize", draw);
  }

  function nearestValue(sw, v) {
    let best = 0;
    sw.values.forEach((x, i) => { if (Math.abs(x - v) < Math.abs(sw.values[best] - v)) best = i; });
    return best;
  }

  // the page's address may choose the first state, numbered from 1 as on the command line
  // (file, task point, joint, sample) with values and view angles in degrees:
  // #scene=1&point=2&fail=1&value=-150&az=-35&el=20 (a trajectory: &sample=50&alternate=1)
  function fromHash() {
    const h = new URLSearchParams(window.location.hash.slice(1));
    if (h.has("scene")) {
      const k = Math.round(Number(h.get("scene"))) - 1;
      state.scene = Math.max(0, Math.min(DATA.scenes.length - 1, k || 0));
    }
    const scene = DATA.scenes[state.scene];
    resetCamera(scene);
    if (h.has("point")) state.point = Number(h.get("point")) || 1;
    if (h.has("fail")) {
      state.failure = Number(h.get("fail")) || 0;
      const sw = scene.failures.find((s) => s.joint === state.failure);
      if (sw) state.value = nearestValue(sw, Number(h.get("value") || 0));
    }
    if (h.has("sample")) state.sample = Math.max(0, Number(h.get("sample")) - 1 || 0);
    if (h.has("alternate")) state.alternate = h.get("alternate") === "1";
    if (h.has("az")) cam.az = Number(h.get("az")) * Math.PI / 180;
    if (h.has("el")) cam.el = Number(h.get("el")) * Math.PI / 180;
  }

  wire();
  fromHash();
  $("scene").value = String(state.scene);
  setupScene();
}());
