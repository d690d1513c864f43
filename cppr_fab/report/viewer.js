// cppr-fab report.html viewer (docs/report-html.md). Plain script; three.js is loaded from the
// page's own text through blob: URLs, so nothing is fetched. Numbers shown are read from the
// exact tables the build computed (report/html_kinematics.py) or composed from them by rigid
// 4x4 transforms in float64, in the order of cppr_fab.model.kinematics.forward.
"use strict";
(function () {
  const started = performance.now(); // the document is parsed up to here
  const data = JSON.parse(document.getElementById("cppr-data").textContent);
  const DEG = Math.PI / 180;
  const SUB = 8; // drawing samples per notch bend
  const $ = (id) => document.getElementById(id);

  function bytes(b64) {
    const s = atob(b64), u = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) u[i] = s.charCodeAt(i);
    return u.buffer;
  }
  const f32 = (b64) => new Float32Array(bytes(b64));
  const u32 = (b64) => new Uint32Array(bytes(b64));
  const u16 = (b64) => new Uint16Array(bytes(b64));

  // ------------------------------------------------------------------ 4x4 transforms (row-major)
  function mul(A, B) {
    const C = new Array(16);
    for (let i = 0; i < 4; i++) for (let j = 0; j < 4; j++) {
      let s = 0;
      for (let k = 0; k < 4; k++) s += A[4 * i + k] * B[4 * k + j];
      C[4 * i + j] = s;
    }
    return C;
  }
  const rotZ = (a) => { const c = Math.cos(a), s = Math.sin(a); return [c, -s, 0, 0, s, c, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]; };
  const transZ = (s) => [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, s, 0, 0, 0, 1];
  // mechanics.Shape.frames: rotation about y by theta, then position (x, 0, z)
  const planar = (x, z, th) => { const c = Math.cos(th), s = Math.sin(th); return [c, 0, s, x, 0, 1, 0, 0, -s, 0, c, z, 0, 0, 0, 1]; };

  // ------------------------------------------------------------------ segment tables
  const K = data.kinematics.segments.length;
  const segs = data.kinematics.segments.map((s) => ({ ...s, kappa: f32(s.kappa) }));
  const robot = data.kind === "robot";
  const nTheta = robot ? data.kinematics.theta_deg.length : 1;

  // the row of segment i's table for joint indices (qi[k], ti[k])
  function rowOf(i, qi, ti) {
    const s = segs[i];
    let r = qi[i];
    for (let a = 1, k = i + 1; k < K; k++, a += 2) {
      r = r * s.axes[a].length + qi[k];
      const psi = (((ti[i] - ti[k]) % nTheta) + nTheta) % nTheta; // psi = theta_i - theta_k on the grid
      r = r * s.axes[a + 1].length + psi;
    }
    return r;
  }

  // drawing chain of segment i at table row r: knots {zm: design-frame z of the tube material, frame}
  function bend(k, L) {
    const a = k * L;
    if (Math.abs(a) < 1e-6) return [L * (a / 2 - a * a * a / 24), L * (1 - a * a / 6), a];
    return [L * (1 - Math.cos(a)) / a, L * Math.sin(a) / a, a];
  }
  function chain(i, r, F, knots) {
    const g = segs[i].geometry, n = g.n, kap = segs[i].kappa;
    let x = 0, z = 0, th = 0;
    for (let j = 0; j < n; j++) {
      const k = kap[r * n + j], L = g.h[j] / (1 - g.gamma_o[j] * k), c = Math.cos(th), s = Math.sin(th); // eq 10
      knots.push({ zm: g.z_bases[j], M: mul(F, planar(x, z, th)) });
      for (let q = 1; q <= SUB; q++) {
        const [u, w, a] = bend(k, L * q / SUB);
        knots.push({ zm: g.z_bases[j] + g.h[j] * q / SUB, M: mul(F, planar(x + c * u + s * w, z - s * u + c * w, th + a)) });
      }
      const [u, w, a] = bend(k, L);
      x += c * u + s * w; z += -s * u + c * w; th += a;
      const reach = g.c + (j === n - 1 ? g.tip_length : 0);
      x += reach * Math.sin(th); z += reach * Math.cos(th);
    }
    const zt = g.z_bases[n - 1] + g.h[n - 1] + g.c + g.tip_length;
    knots.push({ zm: zt, M: mul(F, planar(x, z, th)) });
    return zt;
  }

  // the pose at joint indices: exact tip frames (tables) and the drawing knots
  function pose(J) {
    const knots = [];
    if (!robot) {
      const s = segs[0], r = J.q[0];
      const F = transZ(s.geometry.base_length); // design frame: notch 1's base at z = base_length
      knots.push({ zm: 0, M: transZ(0) });
      chain(0, r, F, knots);
      // shown in the robot base frame, as simulate prints it: notch 1's base at z = base_length
      return { knots, q: s.q[r], tip: [s.tip_x[r], s.tip_z[r] + s.geometry.base_length, s.tip_theta[r] * 180 / Math.PI] };
    }
    const z0 = data.kinematics.z0[J.z0], th = J.t.map((t) => data.kinematics.theta_deg[t] * DEG);
    let F = mul(transZ(z0), rotZ(th[0]));
    knots.push({ zm: 0, M: F });
    let tip = null, arc = 0, zt = 0;
    for (let i = 0; i < K; i++) {
      const s = segs[i], r = rowOf(i, J.q, J.t), b = s.geometry.base_length;
      if (i === 0) F = mul(F, transZ(b));
      else {
        const turned = mul(tip, rotZ(th[i] - th[i - 1]));
        knots.push({ zm: zt + 1e-6, M: turned });
        F = mul(turned, transZ(b - arc));
      }
      zt = chain(i, r, F, knots);
      tip = mul(F, planar(s.tip_x[r], s.tip_z[r], s.tip_theta[r]));
      arc = s.arc[r];
    }
    return { knots, tipFrame: tip, tip: [tip[3], tip[7], tip[11]], dir: [tip[2], tip[6], tip[10]] };
  }

  // ------------------------------------------------------------------ controls
  const J = { z0: 0, q: [], t: [] };
  const listeners = [];
  function slider(id, label, values, index, fmt, unit) {
    const div = document.createElement("div");
    div.className = "joint";
    div.innerHTML = `<label for="slider-${id}"><span>${label}</span><output id="value-${id}"></output></label>` +
      `<input type="range" id="slider-${id}" min="0" max="${values.length - 1}" step="1" value="${index}">` +
      `<div class="ends"><span>${fmt(values[0])}</span><span>${fmt(values[values.length - 1])} ${unit}</span></div>`;
    $("joints").appendChild(div);
    const input = div.querySelector("input"), out = div.querySelector("output");
    const show = () => { out.textContent = `${fmt(values[+input.value])} ${unit}`; };
    input.addEventListener("input", () => { show(); listeners.forEach((f) => f()); });
    show();
    return input;
  }
  const nearest = (arr, v) => arr.reduce((b, x, i) => (Math.abs(x - v) < Math.abs(arr[b] - v) ? i : b), 0);
  const mm3 = (v) => v.toFixed(3), deg0 = (v) => v.toFixed(0);
  const inputs = [];
  if (!robot) {
    const s = segs[0];
    inputs.push(["q", slider("q1", "q (pull + / push −)", s.q, nearest(s.q, data.q_design), mm3, "mm")]);
  } else {
    const k = data.kinematics;
    if (k.z0.length > 1) inputs.push(["z0", slider("z0", "z₀ (advance)", k.z0, 0, mm3, "mm")]);
    for (let i = 0; i < K; i++) {
      inputs.push([`q${i}`, slider(`q${i + 1}`, `q${i + 1} (segment ${i + 1})`, k.q_axes[i], nearest(k.q_axes[i], data.q_design[i]), mm3, "mm")]);
      inputs.push([`t${i}`, slider(`theta${i + 1}`, `θ${i + 1} (segment ${i + 1} turn)`, k.theta_deg, i === 0 ? 0 : nearest(k.theta_deg, 45), deg0, "°")]);
    }
  }
  function read() {
    J.q = []; J.t = []; J.z0 = 0;
    for (const [key, input] of inputs) {
      const v = +input.value;
      if (key === "q") J.q[0] = v;
      else if (key === "z0") J.z0 = v;
      else if (key[0] === "q") J.q[+key.slice(1)] = v;
      else J.t[+key.slice(1)] = v;
    }
    if (robot) for (let i = 0; i < K; i++) J.t[i] = J.t[i] || 0;
    return J;
  }

  const rows = robot ? [["tip x", "tip-x", "mm"], ["tip y", "tip-y", "mm"], ["tip z", "tip-z", "mm"], ["tip direction", "tip-dir", ""]]
    : [["tip x", "tip-x", "mm"], ["tip z", "tip-z", "mm"], ["tip angle", "tip-angle", "°"]];
  $("readout").innerHTML = rows.map(([l, id, u]) => `<tr><th>${l}</th><td><span id="${id}"></span> ${u}</td></tr>`).join("");
  $("frame-note").textContent = robot
    ? "Robot base frame, as cppr-fab simulate --joints prints tip_mm: z along the base axis, θ about it."
    : "Robot base frame (origin at the outer tube's proximal end), bending plane x–z, as cppr-fab simulate --q prints tip x, z and angle.";
  const fmt6 = (v) => v.toFixed(6);
  function showTip(p) {
    if (robot) {
      $("tip-x").textContent = fmt6(p.tip[0]); $("tip-y").textContent = fmt6(p.tip[1]); $("tip-z").textContent = fmt6(p.tip[2]);
      $("tip-dir").textContent = p.dir.map((v) => v.toFixed(4)).join(", ");
    } else {
      $("tip-x").textContent = fmt6(p.tip[0]); $("tip-z").textContent = fmt6(p.tip[1]); $("tip-angle").textContent = fmt6(p.tip[2]);
    }
  }
  // the drawn centreline's last point (float32 curvatures, the page's own arcs), for the test to
  // hold against the exact tip shown: the drawing is of the same solution
  const markDrawn = (p) => { const M = p.knots[p.knots.length - 1].M; document.body.dataset.drawnTip = [M[3], M[7], M[11]].join(" "); };
  let current = pose(read());
  showTip(current);
  markDrawn(current);
  listeners.push(() => { current = pose(read()); showTip(current); markDrawn(current); });
  document.body.dataset.ready = "numbers";
  const marks = { parsed: started, numbers: performance.now() };
  $("mesh-note").textContent = "Meshes on this page: " + data.meshes.map((m) => `${m.name} ${m.faces} triangles (${m.how})`).join("; ") +
    ". The print files keep the exact meshes.";

  // ------------------------------------------------------------------ 3D view
  async function load3d() {
    const text = (id) => $(id).textContent;
    const url = (t) => URL.createObjectURL(new Blob([t], { type: "text/javascript" }));
    const core = url(text("three-core"));
    const mod = url(text("three-module").split('"./three.core.min.js"').join(JSON.stringify(core)));
    const orbit = url(text("three-orbit").split("from 'three'").join("from " + JSON.stringify(mod)));
    const THREE = await import(mod);
    const { OrbitControls } = await import(orbit);
    marks.modules = performance.now();
    return [THREE, OrbitControls];
  }

  // null: no WebGL; else whether it is a software rasteriser (SwiftShader, llvmpipe), where the
  // page renders without multisampling (4x the fragment work for no information)
  function webgl() {
    try {
      const gl = document.createElement("canvas").getContext("webgl2");
      if (!gl) return null;
      const info = gl.getExtension("WEBGL_debug_renderer_info");
      const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
      gl.getExtension("WEBGL_lose_context")?.loseContext();
      document.body.dataset.webgl = name;
      return { software: /swiftshader|llvmpipe|software/i.test(name) };
    } catch (e) { return null; }
  }
  const gl = webgl();

  function build3d(THREE, OrbitControls) {
    const box = $("scene");
    const renderer = new THREE.WebGLRenderer({ antialias: !gl.software, alpha: true });
    renderer.setPixelRatio(gl.software ? 1 : Math.min(window.devicePixelRatio || 1, 2));
    renderer.setSize(box.clientWidth, box.clientHeight);
    box.prepend(renderer.domElement);
    const scene = new THREE.Scene();
    scene.add(new THREE.HemisphereLight(0xffffff, 0x8090a0, 1.6));
    const camera = new THREE.PerspectiveCamera(35, box.clientWidth / box.clientHeight, 0.1, 20000);
    const sun = new THREE.DirectionalLight(0xffffff, 1.8);
    sun.position.set(0.4, 1.0, 0.6);
    camera.add(sun);
    scene.add(camera);
    const colours = { outer: 0x7f93a8, inner: 0xd39b2f };
    const show = { outer: true, inner: true, centreline: true, cloud: true };
    const meshes = data.meshes.map((m) => {
      const src = f32(m.positions), idx = m.index_bits === 32 ? u32(m.index) : u16(m.index), nv = src.length / 3;
      const geo = new THREE.BufferGeometry();
      const pos = new THREE.BufferAttribute(new Float32Array(src.length), 3);
      geo.setAttribute("position", pos);
      geo.setIndex(new THREE.BufferAttribute(idx, 1));
      const mat = new THREE.MeshStandardMaterial({ color: colours[m.tube], metalness: 0.35, roughness: 0.45, flatShading: true,
        side: THREE.DoubleSide, transparent: m.tube === "outer", opacity: m.tube === "outer" ? 0.55 : 1, depthWrite: m.tube !== "outer" });
      const mesh = new THREE.Mesh(geo, mat);
      mesh.renderOrder = m.tube === "outer" ? 1 : 0;
      scene.add(mesh);
      return { m, src, nv, pos, mesh, seg: -1, t: null };
    });
    // each vertex's knot interval is fixed (the material z does not move): found once
    function bind(knots) {
      const zs = knots.map((k) => k.zm);
      for (const e of meshes) {
        e.seg = new Int32Array(e.nv); e.t = new Float32Array(e.nv);
        for (let v = 0; v < e.nv; v++) {
          const z = e.src[3 * v + 2];
          let lo = 0, hi = zs.length - 1;
          if (z < zs[0]) { e.seg[v] = -1; continue; }
          if (z >= zs[hi]) { e.seg[v] = hi; continue; }
          while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (zs[mid] <= z) lo = mid; else hi = mid; }
          e.seg[v] = lo; e.t[v] = (z - zs[lo]) / (zs[lo + 1] - zs[lo]);
        }
      }
    }
    const lineGeo = new THREE.BufferGeometry();
    const line = new THREE.Line(lineGeo, new THREE.LineBasicMaterial({ color: 0xc0392b }));
    line.renderOrder = 2;
    scene.add(line);
    const tipDot = new THREE.Mesh(new THREE.SphereGeometry(1, 16, 12), new THREE.MeshBasicMaterial({ color: 0xc0392b }));
    scene.add(tipDot);
    let cloud = null;
    if (robot && data.workspace) {
      const g = new THREE.BufferGeometry();
      g.setAttribute("position", new THREE.BufferAttribute(f32(data.workspace), 3));
      cloud = new THREE.Points(g, new THREE.PointsMaterial({ color: 0x4a6fa5, size: 1.6, sizeAttenuation: false, transparent: true, opacity: 0.45 }));
    } else if (!robot) { // the tip's path over the q grid, in the design frame
      const s = segs[0], b = s.geometry.base_length, pts = [];
      for (let r = 0; r < s.q.length; r++) pts.push(s.tip_x[r], 0, s.tip_z[r] + b);
      const g = new THREE.BufferGeometry();
      g.setAttribute("position", new THREE.BufferAttribute(new Float32Array(pts), 3));
      cloud = new THREE.Line(g, new THREE.LineDashedMaterial({ color: 0x4a6fa5, dashSize: 1.5, gapSize: 1 }));
      cloud.computeLineDistances();
    }
    if (cloud) scene.add(cloud);
    const axes = new THREE.AxesHelper(10);
    scene.add(axes);

    function apply(p) {
      const kn = p.knots, last = kn.length - 1;
      for (const e of meshes) {
        const a = e.pos.array, s = e.src;
        for (let v = 0; v < e.nv; v++) {
          const x = s[3 * v], y = s[3 * v + 1], z = s[3 * v + 2], i = e.seg[v];
          let M, t = 0, N = null, dz = 0;
          if (i < 0) { M = kn[0].M; dz = z - kn[0].zm; } else if (i >= last) { M = kn[last].M; dz = z - kn[last].zm; } else { M = kn[i].M; N = kn[i + 1].M; t = e.t[v]; }
          let px = M[0] * x + M[1] * y + M[2] * dz + M[3], py = M[4] * x + M[5] * y + M[6] * dz + M[7], pz = M[8] * x + M[9] * y + M[10] * dz + M[11];
          if (N) {
            const qx = N[0] * x + N[1] * y + N[3], qy = N[4] * x + N[5] * y + N[7], qz = N[8] * x + N[9] * y + N[11];
            px += t * (qx - px); py += t * (qy - py); pz += t * (qz - pz);
          }
          a[3 * v] = px; a[3 * v + 1] = py; a[3 * v + 2] = pz;
        }
        e.pos.needsUpdate = true;
        e.mesh.geometry.computeBoundingSphere();
      }
      const lp = new Float32Array(kn.length * 3);
      kn.forEach((k, i) => { lp[3 * i] = k.M[3]; lp[3 * i + 1] = k.M[7]; lp[3 * i + 2] = k.M[11]; });
      lineGeo.setAttribute("position", new THREE.BufferAttribute(lp, 3));
      lineGeo.computeBoundingSphere();
      const tp = robot ? p.tip : [p.tip[0], 0, p.tip[1] + segs[0].geometry.base_length];
      tipDot.position.set(tp[0], tp[1], tp[2]);
    }
    marks.scene = performance.now();
    bind(current.knots);
    apply(current);
    marks.bent = performance.now();

    // camera: looking along -y at the home pose and the cloud, tube axis to the right, x up
    const bb = new THREE.Box3();
    meshes.forEach((e) => bb.expandByObject(e.mesh));
    if (cloud) bb.expandByObject(cloud);
    const c = bb.getCenter(new THREE.Vector3()), size = bb.getSize(new THREE.Vector3());
    const span = Math.max(size.z, size.x * camera.aspect, 1);
    tipDot.scale.setScalar(Math.max(span / 200, 0.2));
    camera.up.set(1, 0, 0);
    camera.position.set(c.x + 0.12 * span, c.y + span * 1.05, c.z - 0.2 * span);
    const controls = new OrbitControls(camera, renderer.domElement);
    controls.target.copy(c);
    controls.update();
    let queued = false, bent = true; // one bend and redraw per frame however many input events arrive
    const draw = () => { queued = false; if (!bent) { apply(current); bent = true; } renderer.render(scene, camera); };
    const render = () => { if (!queued) { queued = true; requestAnimationFrame(draw); } };
    controls.addEventListener("change", render);
    listeners.push(() => { bent = false; render(); });
    const renderNow = () => { queued = false; renderer.render(scene, camera); };
    window.addEventListener("resize", () => {
      camera.aspect = box.clientWidth / box.clientHeight; camera.updateProjectionMatrix();
      renderer.setSize(box.clientWidth, box.clientHeight); render();
    });
    const tg = $("toggles");
    const toggle = (key, label, colour, objs) => {
      const l = document.createElement("label");
      l.innerHTML = `<input type="checkbox" checked><span class="swatch" style="background:${colour}"></span>${label}`;
      l.querySelector("input").addEventListener("change", (ev) => { objs().forEach((o) => { o.visible = ev.target.checked; }); render(); });
      tg.appendChild(l);
    };
    toggle("outer", robot ? "outer tubes (see-through)" : "outer tube (see-through)", "#7f93a8", () => meshes.filter((e) => e.m.tube === "outer").map((e) => e.mesh));
    toggle("inner", robot ? "inner tubes" : "inner tube", "#d39b2f", () => meshes.filter((e) => e.m.tube === "inner").map((e) => e.mesh));
    toggle("centreline", "centreline and tip", "#c0392b", () => [line, tipDot]);
    if (cloud) toggle("cloud", robot ? `workspace (${data.workspace_count || "sampled"} tip positions)` : "tip path over the q range", "#4a6fa5", () => [cloud]);
    renderNow();
    $("status").textContent = "";
    marks.rendered = performance.now();
    // ms since navigation start, per stage (bench/bench_html.py prints them)
    document.body.dataset.readyMs = marks.rendered.toFixed(0);
    document.body.dataset.marks = Object.entries(marks).map(([k, v]) => `${k} ${v.toFixed(0)}`).join(", ");
    document.body.dataset.ready = "3d";
  }

  if (!gl) {
    $("status").textContent = "3D view unavailable: this browser gives no WebGL context (the numbers and tables are complete).";
    document.body.dataset.ready = "no-webgl";
    return;
  }
  load3d().then(([THREE, OrbitControls]) => build3d(THREE, OrbitControls)).catch((e) => {
    $("status").textContent = "3D view failed: " + e;
    console.error("cppr-fab report: 3D view failed", e);
  });
})();
