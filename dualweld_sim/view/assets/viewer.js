/* dualweld_sim pass.html: the cell of a welding pass in three.js, on a timeline.
 *
 * Reads the JSON in <script id="dw-data">: the MuJoCo model (body tree, joints, visible geoms,
 * meshes, sites, cameras), the frames (times, qpos), the seam and bead, the segments and the
 * checks sample by sample. Body poses are computed from qpos here as mj_kinematics does.
 * Units: m, s, rad; quaternions (w, x, y, z) as MuJoCo's; z up. Nothing is fetched.
 */
(function () {
  "use strict";
  const T = window.THREE;
  const D = JSON.parse(document.getElementById("dw-data").textContent);

  // ---------------------------------------------------------------- binary arrays
  function decode(spec) {
    const bin = atob(spec.b64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    const Ctor = {f32: Float32Array, u32: Uint32Array, u8: Uint8Array, i32: Int32Array}[spec.dtype];
    return new Ctor(bytes.buffer);
  }
  const A = {};
  for (const k in D.arrays) A[k] = decode(D.arrays[k]);

  const M = D.model, F = D.frames;
  const nq = M.nq, nframes = F.count, nbody = M.bodies.length;
  const times = A.t, qposAll = A.qpos;
  const duration = times[nframes - 1];

  // ---------------------------------------------------------------- kinematics (mj_kinematics)
  function qmul(a, b, o) {  // o = a * b, (w, x, y, z)
    const w = a[0]*b[0] - a[1]*b[1] - a[2]*b[2] - a[3]*b[3];
    const x = a[0]*b[1] + a[1]*b[0] + a[2]*b[3] - a[3]*b[2];
    const y = a[0]*b[2] - a[1]*b[3] + a[2]*b[0] + a[3]*b[1];
    const z = a[0]*b[3] + a[1]*b[2] - a[2]*b[1] + a[3]*b[0];
    o[0] = w; o[1] = x; o[2] = y; o[3] = z; return o;
  }
  function qrot(q, v, o) {  // o = q v q*
    const [w, x, y, z] = q, [vx, vy, vz] = v;
    const tx = 2 * (y*vz - z*vy), ty = 2 * (z*vx - x*vz), tz = 2 * (x*vy - y*vx);
    o[0] = vx + w*tx + (y*tz - z*ty); o[1] = vy + w*ty + (z*tx - x*tz);
    o[2] = vz + w*tz + (x*ty - y*tx); return o;
  }
  function qnorm(q) {
    const n = Math.hypot(q[0], q[1], q[2], q[3]) || 1;
    q[0] /= n; q[1] /= n; q[2] /= n; q[3] /= n; return q;
  }
  const xpos = new Float64Array(3 * nbody), xquat = new Float64Array(4 * nbody);
  const qcur = new Float64Array(nq);
  /** Body poses in world for joint positions q (nq): fills xpos, xquat. */
  function kinematics(q) {
    xquat.set([1, 0, 0, 0], 0); xpos.set([0, 0, 0], 0);
    const p = [0, 0, 0], r = [0, 0, 0, 0], v = [0, 0, 0], ql = [0, 0, 0, 0], tmp = [0, 0, 0, 0];
    for (let b = 1; b < nbody; b++) {
      const B = M.bodies[b], pa = B.parent;
      const pp = [xpos[3*pa], xpos[3*pa+1], xpos[3*pa+2]];
      const pq = [xquat[4*pa], xquat[4*pa+1], xquat[4*pa+2], xquat[4*pa+3]];
      qrot(pq, B.pos, v); p[0] = pp[0] + v[0]; p[1] = pp[1] + v[1]; p[2] = pp[2] + v[2];
      qmul(pq, B.quat, r);
      for (const J of B.joints) {
        const a = J.qadr;
        if (J.type === "free") {
          p[0] = q[a]; p[1] = q[a+1]; p[2] = q[a+2];
          r[0] = q[a+3]; r[1] = q[a+4]; r[2] = q[a+5]; r[3] = q[a+6]; qnorm(r);
          continue;
        }
        const anchor = qrot(r, J.pos, [0, 0, 0]);
        anchor[0] += p[0]; anchor[1] += p[1]; anchor[2] += p[2];
        if (J.type === "slide") {
          const ax = qrot(r, J.axis, [0, 0, 0]), d = q[a] - M.qpos0[a];
          p[0] += ax[0]*d; p[1] += ax[1]*d; p[2] += ax[2]*d;
          continue;
        }
        if (J.type === "hinge") {
          const ang = (q[a] - M.qpos0[a]) / 2, s = Math.sin(ang);
          ql[0] = Math.cos(ang); ql[1] = J.axis[0]*s; ql[2] = J.axis[1]*s; ql[3] = J.axis[2]*s;
        } else {  // ball
          ql[0] = q[a]; ql[1] = q[a+1]; ql[2] = q[a+2]; ql[3] = q[a+3]; qnorm(ql);
        }
        qmul(r, ql, tmp); r[0] = tmp[0]; r[1] = tmp[1]; r[2] = tmp[2]; r[3] = tmp[3]; qnorm(r);
        const off = qrot(r, J.pos, [0, 0, 0]);  // off-centre rotation about the anchor
        p[0] = anchor[0] - off[0]; p[1] = anchor[1] - off[1]; p[2] = anchor[2] - off[2];
      }
      xpos[3*b] = p[0]; xpos[3*b+1] = p[1]; xpos[3*b+2] = p[2];
      xquat[4*b] = r[0]; xquat[4*b+1] = r[1]; xquat[4*b+2] = r[2]; xquat[4*b+3] = r[3];
    }
  }
  function bodyQuat(b) { return [xquat[4*b], xquat[4*b+1], xquat[4*b+2], xquat[4*b+3]]; }
  function bodyPos(b) { return [xpos[3*b], xpos[3*b+1], xpos[3*b+2]]; }
  /** World pose of a point/frame (pos, quat) fixed in body b. */
  function inBody(b, pos, quat) {
    const bq = bodyQuat(b), v = qrot(bq, pos, [0, 0, 0]), bp = bodyPos(b);
    return {pos: [bp[0] + v[0], bp[1] + v[1], bp[2] + v[2]],
            quat: quat ? qmul(bq, quat, [0, 0, 0, 0]) : bq};
  }
  function site(name) { const s = M.sites[name]; return s ? inBody(s.body, s.pos, s.quat) : null; }
  function subtreeCom(b) {  // MuJoCo's subtree centre of mass of body b
    let m = 0; const c = [0, 0, 0];
    for (let k = b; k < nbody; k++) {
      let a = k; while (a > b) a = M.bodies[a].parent;
      if (a !== b) continue;
      const w = M.bodies[k].mass, ip = inBody(k, M.bodies[k].ipos).pos;
      m += w; c[0] += w*ip[0]; c[1] += w*ip[1]; c[2] += w*ip[2];
    }
    return m > 0 ? [c[0]/m, c[1]/m, c[2]/m] : bodyPos(b);
  }

  /** Frame index and fraction at time t (s). */
  function frameAt(t) {
    let lo = 0, hi = nframes - 1;
    if (t <= times[0]) return [0, 0];
    if (t >= times[hi]) return [hi, 0];
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (times[mid] <= t) lo = mid; else hi = mid; }
    const span = times[lo + 1] - times[lo];
    return [lo, span > 0 ? (t - times[lo]) / span : 0];
  }
  function qposAt(t) {
    const [i, f] = frameAt(t), j = Math.min(i + 1, nframes - 1);
    for (let k = 0; k < nq; k++) qcur[k] = qposAll[i*nq + k] * (1 - f) + qposAll[j*nq + k] * f;
    return qcur;
  }

  // ---------------------------------------------------------------- three.js scene
  const canvas = document.getElementById("dw-canvas");
  const renderer = new T.WebGLRenderer({canvas, antialias: false, powerPreference: "high-performance"});
  // resolution scale while the picture moves: adapted to keep ~30 frames/s on a software
  // WebGL (SwiftShader fills a few Mpx/s per core); a still picture is drawn at full size
  let motionScale = 1, stillScale = Math.min(window.devicePixelRatio || 1, 2), moving = false;
  renderer.setPixelRatio(stillScale);
  const scene = new T.Scene();
  scene.background = new T.Color().setRGB(0.72, 0.78, 0.85, T.SRGBColorSpace);
  const camera = new T.PerspectiveCamera(45, 1, 0.01, 100);
  camera.up.set(0, 0, 1);
  scene.add(camera);

  // Lit per vertex (Gouraud): a key light from above the camera's left and a sky/ground term,
  // in view space. Per-fragment lighting (three's Phong) cost ~5x the frame time on SwiftShader.
  const VS = `uniform vec3 color; uniform float highlight; attribute vec3 rgb; varying vec3 vCol;
    void main() {
      vec3 n = normalize(normalMatrix * normal);
      vec3 key = normalize(vec3(-0.35, 0.55, 0.75));
      float d = max(dot(n, key), 0.0), back = max(-n.z, 0.0);
      vec3 up = normalize((viewMatrix * vec4(0.0, 0.0, 1.0, 0.0)).xyz);
      float sky = 0.5 + 0.5 * dot(n, up);
      vCol = color * rgb * (0.28 + 0.22 * sky + 0.62 * d + 0.12 * back) + vec3(highlight) * vec3(0.45, 0.32, 0.0);
      gl_Position = projectionMatrix * modelViewMatrix * vec4(position, 1.0);
    }`;
  const FS = `uniform float opacity; varying vec3 vCol;
    void main() { gl_FragColor = vec4(min(vCol, vec3(1.0)), opacity); }`;
  function litMaterial(rgba, opts) {  // rgba as MuJoCo gives it: display (sRGB) values
    return new T.ShaderMaterial(Object.assign({vertexShader: VS, fragmentShader: FS,
      uniforms: {color: {value: new T.Vector3(rgba[0], rgba[1], rgba[2])}, opacity: {value: rgba[3]},
                 highlight: {value: 0}},
      transparent: rgba[3] < 1}, opts || {}));
  }

  function srgb(rgba) { return new T.Color().setRGB(rgba[0], rgba[1], rgba[2], T.SRGBColorSpace); }
  function wxyz(q) { return new T.Quaternion(q[1], q[2], q[3], q[0]); }

  const meshGeoms = {};
  function meshGeometry(k) {
    if (meshGeoms[k]) return meshGeoms[k];
    const m = M.meshes[k];
    const vert = A.mesh_vert.subarray(3*m.v0, 3*(m.v0 + m.nv));
    const face = A.mesh_face.subarray(3*m.f0, 3*(m.f0 + m.nf));
    let g = new T.BufferGeometry();
    g.setAttribute("position", new T.BufferAttribute(new Float32Array(vert), 3));
    g.setIndex(new T.BufferAttribute(new Uint32Array(face), 1));
    g = g.toNonIndexed();   // flat facets, as MuJoCo draws a mesh without normals
    g.computeVertexNormals();
    meshGeoms[k] = g;
    return g;
  }
  function geometry(G) {
    const s = G.size;
    switch (G.type) {
      case "box": return new T.BoxGeometry(2*s[0], 2*s[1], 2*s[2]);
      case "sphere": return new T.SphereGeometry(s[0], 24, 16);
      case "ellipsoid": { const g = new T.SphereGeometry(1, 24, 16); g.scale(s[0], s[1], s[2]); return g; }
      case "cylinder": { const g = new T.CylinderGeometry(s[0], s[0], 2*s[1], 28); g.rotateX(Math.PI/2); return g; }
      case "capsule": { const g = new T.CapsuleGeometry(s[0], 2*s[1], 6, 20); g.rotateX(Math.PI/2); return g; }
      case "plane": {
        const half = Math.max(M.extent, 1.0) * 1.5;
        return new T.PlaneGeometry(2*(s[0] > 0 ? s[0] : half), 2*(s[1] > 0 ? s[1] : half));
      }
      case "mesh": return meshGeometry(G.mesh);
    }
    return null;
  }
  const bodyNodes = [];
  for (let b = 0; b < nbody; b++) {
    const o = new T.Object3D();
    o.matrixAutoUpdate = false;
    bodyNodes.push(o); scene.add(o);
  }
  // Opaque geoms of a body are merged into one mesh with per-vertex colours (draw calls cost
  // more than triangles on SwiftShader); each keeps its triangle range, for picking.
  const pickable = [];
  const byBody = new Map();
  for (const G of M.geoms) {
    const geo0 = geometry(G);
    if (!geo0) continue;
    let geo = geo0.index ? geo0.toNonIndexed() : geo0.clone();
    for (const k of Object.keys(geo.attributes)) if (k !== "position" && k !== "normal") geo.deleteAttribute(k);
    geo.applyMatrix4(new T.Matrix4().compose(new T.Vector3(...G.pos), wxyz(G.quat), new T.Vector3(1, 1, 1)));
    if (G.type === "plane" || G.rgba[3] < 1) {  // own mesh: two-sided or see-through
      const n = geo.getAttribute("position").count, rgb = new Float32Array(3 * n).fill(1);
      geo.setAttribute("rgb", new T.BufferAttribute(rgb, 3));
      const mesh = new T.Mesh(geo, litMaterial(G.rgba, {side: G.type === "plane" ? T.DoubleSide : T.FrontSide}));
      mesh.userData = {ranges: [[0, n / 3, G]]};
      bodyNodes[G.body].add(mesh); pickable.push(mesh);
    } else {
      if (!byBody.has(G.body)) byBody.set(G.body, []);
      byBody.get(G.body).push([geo, G]);
    }
    if (G.type === "plane" && G.body === 0) {
      const grid = new T.GridHelper(2 * Math.max(M.extent, 1.0) * 1.5, 12, 0x4a5460, 0x6a7480);
      grid.rotation.x = Math.PI / 2;
      grid.position.set(G.pos[0], G.pos[1], G.pos[2] + 0.0005);
      scene.add(grid);
    }
  }
  for (const [b, parts] of byBody) {
    let nv = 0;
    for (const [g] of parts) nv += g.getAttribute("position").count;
    const pos = new Float32Array(3 * nv), nrm = new Float32Array(3 * nv), rgb = new Float32Array(3 * nv);
    const ranges = [];
    let v = 0;
    for (const [g, G] of parts) {
      const n = g.getAttribute("position").count;
      pos.set(g.getAttribute("position").array, 3 * v); nrm.set(g.getAttribute("normal").array, 3 * v);
      for (let i = 0; i < n; i++) rgb.set(G.rgba.slice(0, 3), 3 * (v + i));
      ranges.push([v / 3, (v + n) / 3, G]);
      v += n;
    }
    const geo = new T.BufferGeometry();
    geo.setAttribute("position", new T.BufferAttribute(pos, 3));
    geo.setAttribute("normal", new T.BufferAttribute(nrm, 3));
    geo.setAttribute("rgb", new T.BufferAttribute(rgb, 3));
    const mesh = new T.Mesh(geo, litMaterial([1, 1, 1, 1]));
    mesh.userData = {ranges};
    bodyNodes[b].add(mesh); pickable.push(mesh);
  }
  // All bodies' opaque meshes drawn in one call: each vertex carries its body's index and the
  // vertex shader places it with that body's pose (a uniform array). The per-body meshes stay
  // in the scene, hidden, for picking (the raycaster does not skip hidden objects).
  const MAX_ONE_DRAW = 60;
  const merged = pickable.filter(m => m.userData.ranges && m.material.uniforms && !m.material.transparent &&
                                      m.material.side === T.FrontSide);
  let oneDraw = null;
  const bodyMats = [];
  if (nbody <= MAX_ONE_DRAW && merged.length > 1) {
    let nv = 0;
    for (const m of merged) nv += m.geometry.getAttribute("position").count;
    const pos = new Float32Array(3 * nv), nrm = new Float32Array(3 * nv), rgb = new Float32Array(3 * nv);
    const bid = new Float32Array(nv);
    let v = 0;
    for (const m of merged) {
      const g = m.geometry, n = g.getAttribute("position").count, b = bodyNodes.indexOf(m.parent);
      pos.set(g.getAttribute("position").array, 3 * v); nrm.set(g.getAttribute("normal").array, 3 * v);
      rgb.set(g.getAttribute("rgb").array, 3 * v); bid.fill(b, v, v + n);
      m.userData.oneDrawStart = v; m.visible = false;
      v += n;
    }
    for (let b = 0; b < nbody; b++) bodyMats.push(new T.Matrix4());
    const g = new T.BufferGeometry();
    g.setAttribute("position", new T.BufferAttribute(pos, 3));
    g.setAttribute("normal", new T.BufferAttribute(nrm, 3));
    g.setAttribute("rgb", new T.BufferAttribute(rgb, 3));
    g.setAttribute("bidx", new T.BufferAttribute(bid, 1));
    const mat = litMaterial([1, 1, 1, 1], {uniforms: {color: {value: new T.Vector3(1, 1, 1)}, opacity: {value: 1},
      highlight: {value: 0}, bodyMat: {value: bodyMats}},
      vertexShader: "#define NB " + nbody + "\nuniform mat4 bodyMat[NB]; attribute float bidx;\n" +
        VS.replace("normalize(normalMatrix * normal)", "normalize(mat3(viewMatrix) * (mat3(bodyMat[int(bidx + 0.5)]) * normal))")
          .replace("projectionMatrix * modelViewMatrix * vec4(position, 1.0)",
                   "projectionMatrix * viewMatrix * (bodyMat[int(bidx + 0.5)] * vec4(position, 1.0))")});
    oneDraw = new T.Mesh(g, mat);
    oneDraw.frustumCulled = false;
    scene.add(oneDraw);
  }

  /** The geom a hit triangle belongs to. */
  function geomOfHit(hit) {
    for (const r of hit.object.userData.ranges || []) if (hit.faceIndex >= r[0] && hit.faceIndex < r[1]) return r;
    return null;
  }

  // seam samples and bead, in work_frame (moves with the part)
  const S = D.seam;
  const seamNode = new T.Object3D();
  seamNode.matrixAutoUpdate = false;
  scene.add(seamNode);
  const nseam = S.count;
  const seamP = A.seam_p, seamN = A.seam_n, seamFail = A.seam_fail;
  const OK_RGB = [0.10, 0.75, 0.95], FAIL_RGB = [1.0, 0.05, 0.05];
  let redSamples = 0;
  const failIdx = [], okIdx = [];
  for (let k = 0; k < nseam; k++) (seamFail[k] ? failIdx : okIdx).push(k);
  redSamples = failIdx.length;
  function lifted(k, out, i) {
    for (let c = 0; c < 3; c++) out[3*i + c] = seamP[3*k + c] + seamN[3*k + c] * S.lift;
  }
  {  // the seam as a line (at most ~800 vertices), cyan, red where a sample fails
    const step = Math.max(1, Math.ceil(nseam / 800)), idx = [];
    for (let k = 0; k < nseam; k += step) idx.push(k);
    if (nseam && idx[idx.length - 1] !== nseam - 1) idx.push(nseam - 1);
    const pos = new Float32Array(3 * idx.length), col = new Float32Array(3 * idx.length);
    idx.forEach((k, i) => {
      lifted(k, pos, i);
      let bad = false;
      for (let j = k; j < Math.min(k + step, nseam); j++) bad = bad || seamFail[j] !== 0;
      col.set(bad ? FAIL_RGB : OK_RGB, 3 * i);
    });
    const g = new T.BufferGeometry();
    g.setAttribute("position", new T.BufferAttribute(pos, 3));
    g.setAttribute("color", new T.BufferAttribute(col, 3));
    seamNode.add(new T.Line(g, new T.LineBasicMaterial({vertexColors: true})));
  }
  let failPoints = null;
  if (failIdx.length) {  // every failing sample as a red dot, drawn over the part
    const pos = new Float32Array(3 * failIdx.length);
    failIdx.forEach((k, i) => lifted(k, pos, i));
    const g = new T.BufferGeometry();
    g.setAttribute("position", new T.BufferAttribute(pos, 3));
    failPoints = new T.Points(g, new T.PointsMaterial({color: new T.Color().setRGB(...FAIL_RGB, T.SRGBColorSpace),
      size: 6, sizeAttenuation: false, depthTest: false}));
    failPoints.renderOrder = 2;
    seamNode.add(failPoints);
  }

  // bead: a six-sided tube along the seam, drawn up to the samples laid so far
  const RAD = S.bead_radius, SIDES = 6;
  const beadLink = A.bead_link;
  const bpos = new Float32Array(Math.max(nseam - 1, 0) * SIDES * 4 * 3);
  const bnrm = new Float32Array(bpos.length);
  const bidx = new Uint32Array(Math.max(nseam - 1, 0) * SIDES * 6);
  function ring(k, out) {  // SIDES points around sample k: centre lifted by RAD along the normal
    const p = [seamP[3*k], seamP[3*k+1], seamP[3*k+2]], n = [seamN[3*k], seamN[3*k+1], seamN[3*k+2]];
    const t = [A.seam_t[3*k], A.seam_t[3*k+1], A.seam_t[3*k+2]];
    const b = [t[1]*n[2] - t[2]*n[1], t[2]*n[0] - t[0]*n[2], t[0]*n[1] - t[1]*n[0]];
    for (let s = 0; s < SIDES; s++) {
      const a = 2 * Math.PI * s / SIDES, c = Math.cos(a), sn = Math.sin(a);
      const d = [n[0]*c + b[0]*sn, n[1]*c + b[1]*sn, n[2]*c + b[2]*sn];
      out.push([p[0] + n[0]*RAD*0.6 + d[0]*RAD, p[1] + n[1]*RAD*0.6 + d[1]*RAD,
                p[2] + n[2]*RAD*0.6 + d[2]*RAD, d]);
    }
  }
  for (let k = 0; k + 1 < nseam; k++) {
    if (!beadLink[k]) continue;  // a gap between seam pieces: nothing laid across it
    const r0 = [], r1 = []; ring(k, r0); ring(k + 1, r1);
    for (let s = 0; s < SIDES; s++) {
      const s2 = (s + 1) % SIDES, base = (k * SIDES + s) * 4;
      [r0[s], r0[s2], r1[s2], r1[s]].forEach((v, i) => {
        bpos.set([v[0], v[1], v[2]], 3 * (base + i)); bnrm.set(v[3], 3 * (base + i));
      });
      bidx.set([base, base + 1, base + 2, base, base + 2, base + 3], (k * SIDES + s) * 6);
    }
  }
  const beadGeo = new T.BufferGeometry();
  beadGeo.setAttribute("position", new T.BufferAttribute(bpos, 3));
  beadGeo.setAttribute("normal", new T.BufferAttribute(bnrm, 3));
  beadGeo.setIndex(new T.BufferAttribute(bidx, 1));
  // one colour per pass of a multi-pass weld (D.passes, A.seam_pass), else the bead's orange
  const brgb = new Float32Array(bpos.length).fill(1);
  if (D.passes && A.seam_pass) {
    for (let k = 0; k + 1 < nseam; k++) {
      const c = D.passes[A.seam_pass[k]].rgb;
      for (let v = 0; v < SIDES * 4; v++) brgb.set(c, 3 * (k * SIDES * 4 + v));
    }
  }
  beadGeo.setAttribute("rgb", new T.BufferAttribute(brgb, 3));
  beadGeo.setDrawRange(0, 0);
  const bead = new T.Mesh(beadGeo, litMaterial(D.passes ? [1, 1, 1, 1] : [1.0, 0.55, 0.1, 1.0]));
  bead.userData = {label: "bead (the weld laid so far)"};
  seamNode.add(bead);

  // the torch tip marker: a small glowing sphere while the arc is on
  const arcGlow = new T.Mesh(new T.SphereGeometry(0.006, 12, 8), new T.MeshBasicMaterial({color: 0xfff2a0}));
  arcGlow.userData = {label: "arc"};
  scene.add(arcGlow);

  // ---------------------------------------------------------------- state at time t
  const checks = D.checks, segs = D.segments;
  const seriesVals = checks.map(c => c.series ? A["check_" + c.series] : null);
  function arcOnAt(i) { return A.arc[i] === 1; }
  function segmentAt(t) {
    for (const s of segs) if (t >= s.t0 - 1e-9 && t <= s.t1 + 1e-9) return s;
    return segs.length ? segs[segs.length - 1] : null;
  }
  function failingAt(c, t) {
    for (const sp of c.spans) if (t >= sp[0] - 1e-9 && t <= sp[1] + 1e-9) return true;
    return false;
  }
  /** Status of every check at time t: [{name, value, limit, unit, failing, evaluated}]. */
  function statusAt(t) {
    const [i] = frameAt(t);
    return checks.map((c, k) => {
      const arr = seriesVals[k];
      const v = arr ? arr[i] : NaN;
      return {name: c.name, value: v, limit: c.limit, unit: c.unit, passed: c.passed,
              sampled: !!arr, evaluated: arr ? !Number.isNaN(v) : false,
              // unsampled: failing from its worst time on (as the MP4's overlay)
              failing: arr ? failingAt(c, t) : !c.passed &&
                (c.worst_time_s == null || t >= c.worst_time_s - 1e-9)};
    });
  }

  let tNow = 0, dirty = true;
  function applyTime(t) {
    tNow = Math.min(Math.max(t, 0), duration);
    kinematics(qposAt(tNow));
    const m = new T.Matrix4(), qq = new T.Quaternion(), pv = new T.Vector3(), one = new T.Vector3(1, 1, 1);
    for (let b = 0; b < nbody; b++) {
      pv.set(xpos[3*b], xpos[3*b+1], xpos[3*b+2]); qq.copy(wxyz(bodyQuat(b)));
      bodyNodes[b].matrix.compose(pv, qq, one); bodyNodes[b].matrixWorldNeedsUpdate = true;
      if (oneDraw) bodyMats[b].copy(bodyNodes[b].matrix);
    }
    const wf = site(S.site);
    if (wf) {
      seamNode.matrix.compose(new T.Vector3(...wf.pos), wxyz(wf.quat), one);
      seamNode.matrixWorldNeedsUpdate = true;
    }
    const [i] = frameAt(tNow);
    beadGeo.setDrawRange(0, Math.max(A.laid[i] - 1, 0) * SIDES * 6);
    const tip = site("torch_tip");
    arcGlow.visible = !!tip && arcOnAt(i);
    if (tip) arcGlow.position.set(...tip.pos);
    updateHud(i, !playing);
    dirty = true;
  }

  // ---------------------------------------------------------------- cameras
  const controls = new T.OrbitControls(camera, canvas);
  controls.enableDamping = false;
  let follow = null;  // a preset that moves with the pass until the user turns the view
  let orbiting = false;
  controls.addEventListener("start", () => { follow = null; markPreset(null); orbiting = true; });
  controls.addEventListener("end", () => { orbiting = false; dirty = true; });
  controls.addEventListener("change", () => { dirty = true; });
  function place(eye, target, fovy) {
    camera.position.set(...eye); controls.target.set(...target);
    if (fovy) { camera.fov = fovy; camera.updateProjectionMatrix(); }
    camera.lookAt(...target); controls.update();
  }
  function robotBodies(name) {
    const out = [];
    M.bodies.forEach((B, b) => { if (B.name.startsWith(name + "/")) out.push(b); });
    return out;
  }
  function centroid(bs) {
    const c = [0, 0, 0];
    for (const b of bs) { const p = bodyPos(b); c[0] += p[0]; c[1] += p[1]; c[2] += p[2]; }
    return bs.length ? c.map(x => x / bs.length) : M.center.slice();
  }
  const ext = Math.max(M.extent, 0.5), ctr = M.center;
  const presets = {};
  const mp4cam = M.cameras.find(c => c.name === D.video_camera);
  presets["MP4 view"] = () => {
    if (mp4cam) {
      const e = inBody(mp4cam.body, mp4cam.pos, mp4cam.quat);
      let target;
      if (mp4cam.mode === "targetbodycom" && mp4cam.target >= 0) target = subtreeCom(mp4cam.target);
      else if (mp4cam.mode === "targetbody" && mp4cam.target >= 0) target = bodyPos(mp4cam.target);
      else {  // look along the camera's -z
        const dir = qrot(e.quat, [0, 0, -1], [0, 0, 0]);
        target = [e.pos[0] + dir[0], e.pos[1] + dir[1], e.pos[2] + dir[2]];
      }
      place(e.pos, target, mp4cam.fovy);
    } else {  // the MP4's free camera: azimuth 135, elevation -25 deg at 1.5 extents
      const az = 135 * Math.PI / 180, el = -25 * Math.PI / 180, d = 1.5 * ext;
      place([ctr[0] - d*Math.cos(el)*Math.cos(az), ctr[1] - d*Math.cos(el)*Math.sin(az),
             ctr[2] - d*Math.sin(el)], ctr, 45);
    }
  };
  presets["torch close-up"] = () => {
    const tip = site("torch_tip"); if (!tip) return;
    const ax = qrot(tip.quat, [0, 0, 1], [0, 0, 0]);  // torch axis (wire direction)
    const side = [-ax[1], ax[0], 0], n = Math.hypot(side[0], side[1]) || 1;
    const d = 0.45;
    place([tip.pos[0] - ax[0]*d*0.6 + side[0]/n*d*0.8, tip.pos[1] - ax[1]*d*0.6 + side[1]/n*d*0.8,
           tip.pos[2] + 0.5*d], tip.pos, 40);
  };
  presets["top"] = () => place([ctr[0], ctr[1] - 0.02*ext, ctr[2] + 2.2*ext], ctr, 45);
  for (const r of D.robots) {
    presets[r.name] = () => {  // from outside the cell, far enough to see the whole robot
      const bs = robotBodies(r.name), c = centroid(bs);
      let reach = 0.3;
      for (const b of bs) { const p = bodyPos(b); reach = Math.max(reach, Math.hypot(p[0] - c[0], p[1] - c[1], p[2] - c[2])); }
      const away = [c[0] - ctr[0], c[1] - ctr[1]], n = Math.hypot(away[0], away[1]) || 1;
      const d = 3.2 * reach + 0.4, ux = away[0] / n, uy = away[1] / n;
      place([c[0] + (ux * 0.9 - uy * 0.45) * d, c[1] + (uy * 0.9 + ux * 0.45) * d, c[2] + 0.45 * d], c, 45);
    };
  }
  const presetButtons = {};
  function markPreset(name) {
    for (const k in presetButtons) presetButtons[k].classList.toggle("on", k === name);
  }
  function setCamera(name) {
    if (!presets[name]) return false;
    follow = name; presets[name](); markPreset(name); return true;
  }

  // ---------------------------------------------------------------- HUD
  const $ = id => document.getElementById(id);
  $("dw-title").textContent = D.scene;
  $("dw-verdict").textContent = D.passed ? "PASSED" : "FAILED: " + D.failed_checks.join(", ");
  $("dw-verdict").className = D.passed ? "ok" : "bad";
  const slider = $("dw-slider");
  slider.max = String(duration); slider.step = String(Math.max(duration / 5000, 0.001));
  const rows = $("dw-checks");
  const rowEls = checks.map(c => {
    const tr = document.createElement("tr");
    tr.innerHTML = `<td class="dot"></td><td>${c.name}</td><td class="val"></td><td class="fin"></td>`;
    tr.title = (c.detail || "") + " (now: value at this time; last column: the whole pass)";
    rows.appendChild(tr);
    return tr;
  });
  function fmt(v) { return Math.abs(v) >= 100 ? v.toFixed(0) : Math.abs(v) >= 1 ? v.toFixed(2) : v.toPrecision(2); }
  const hudText = new Map();
  function setText(el, text, cls) {  // write only what changed (DOM writes cost frames)
    const key = text + "|" + (cls === undefined ? "" : cls);
    if (hudText.get(el) === key) return;
    hudText.set(el, key); el.textContent = text; if (cls !== undefined) el.className = cls;
  }
  let hudLast = -1;
  function updateHud(i, force) {
    const now = performance.now();
    if (!force && playing && now - hudLast < 100) return;  // 10 updates/s while playing
    hudLast = now;
    setText($("dw-time"), tNow.toFixed(2) + " / " + duration.toFixed(2) + " s");
    const s = segmentAt(tNow);
    setText($("dw-seg"), s ? (s.pass ? `pass ${s.pass} (${D.passes.findIndex(p => p.name === s.pass) + 1}/${D.passes.length}) · ` : "") + s.name : "");
    const on = arcOnAt(i);
    setText($("dw-arc"), on ? "ARC ON" : "arc off", on ? "arc on" : "arc");
    if (document.activeElement !== slider) slider.value = String(tNow);
    statusAt(tNow).forEach((st, k) => {
      const tr = rowEls[k];
      const cls = st.failing ? "bad" : (st.sampled && !st.evaluated ? "na" : "ok");
      if (tr.className !== cls) tr.className = cls;
      setText(tr.children[2], st.sampled ? (st.evaluated ? `${fmt(st.value)} ${checks[k].lower_bound ? "≥" : "≤"}` +
        ` ${fmt(st.limit)} ${st.unit}` : "—") : "");
      setText(tr.children[3], st.passed ? "✓" : "✗ FAIL", st.passed ? "fin ok" : "fin bad");
    });
  }
  // failing spans to jump to
  const jumps = $("dw-jumps");
  const spans = [];
  checks.forEach(c => c.spans.forEach(sp => spans.push([sp[0], sp[1], c.name])));
  spans.sort((a, b) => a[0] - b[0]);
  if (!spans.length) jumps.textContent = "no failing samples";
  spans.slice(0, 40).forEach(sp => {
    const b = document.createElement("button");
    b.textContent = `${sp[2]} ${sp[0].toFixed(2)}–${sp[1].toFixed(2)} s`;
    b.className = "jump";
    b.onclick = () => { pause(); applyTime(sp[0]); setCamera("torch close-up"); };
    jumps.appendChild(b);
  });
  if (spans.length > 40) jumps.appendChild(document.createTextNode(` … ${spans.length - 40} more`));
  const camBox = $("dw-cams");
  for (const name in presets) {
    const b = document.createElement("button");
    b.textContent = name; b.onclick = () => setCamera(name);
    presetButtons[name] = b; camBox.appendChild(b);
  }

  // ---------------------------------------------------------------- timeline
  let playing = false, speed = 1, last = null, frames = 0;
  function play() { if (tNow >= duration) tNow = 0; playing = true; last = null; $("dw-play").textContent = "❚❚ pause"; }
  function pause() { playing = false; $("dw-play").textContent = "▶ play"; }
  $("dw-play").onclick = () => (playing ? pause() : play());
  $("dw-speed").onchange = e => { speed = parseFloat(e.target.value); };
  slider.oninput = () => { pause(); applyTime(parseFloat(slider.value)); };
  document.addEventListener("keydown", e => {
    if (e.key === " ") { e.preventDefault(); playing ? pause() : play(); }
  });

  // click (not drag) on a geom names it
  const ray = new T.Raycaster(), ndc = new T.Vector2();
  let down = null;
  canvas.addEventListener("pointerdown", e => { down = [e.clientX, e.clientY]; });
  canvas.addEventListener("pointerup", e => {
    if (down && Math.hypot(e.clientX - down[0], e.clientY - down[1]) < 4) pick(e.clientX, e.clientY);
    down = null;
  });
  let picked = null;
  function shade(p, f) {  // brighten (f > 1) or restore (f = 1) the picked geom's triangles
    const [mesh, r] = p, a = mesh.geometry.getAttribute("rgb"), base = r[2].type === "plane" || r[2].rgba[3] < 1 ? [1, 1, 1] : r[2].rgba;
    const c = [Math.min(base[0] * f, 1), Math.min(base[1] * f, 1), Math.min(base[2] * f, 1)];
    for (let i = 3 * r[0]; i < 3 * r[1]; i++) a.setXYZ(i, ...c);
    a.needsUpdate = true;
    if (oneDraw && mesh.userData.oneDrawStart !== undefined) {  // the drawn copy
      const o = oneDraw.geometry.getAttribute("rgb"), s0 = mesh.userData.oneDrawStart;
      for (let i = 3 * r[0]; i < 3 * r[1]; i++) o.setXYZ(s0 + i, ...c);
      o.needsUpdate = true;
    }
  }
  function pick(x, y) {
    const r = canvas.getBoundingClientRect();
    ndc.set(((x - r.left) / r.width) * 2 - 1, -((y - r.top) / r.height) * 2 + 1);
    ray.setFromCamera(ndc, camera);
    const hit = ray.intersectObjects(pickable.concat([bead]), false)[0];
    if (picked) shade(picked, 1);
    const range = hit ? geomOfHit(hit) : null;
    picked = range ? [hit.object, range] : null;
    if (picked) shade(picked, 1.6);
    dirty = true;
    const label = range ? range[2].label : hit ? hit.object.userData.label || "" : "";
    $("dw-picked").textContent = label ? "clicked: " + label : "click a part to name it";
    return label;
  }

  let sizeKey = "";
  function resize(scale) {
    const w = canvas.clientWidth, h = canvas.clientHeight, key = `${w}x${h}@${scale}`;
    if (key !== sizeKey) {
      sizeKey = key; renderer.setPixelRatio(scale); renderer.setSize(w, h, false);
      camera.aspect = w / Math.max(h, 1); camera.updateProjectionMatrix();
    }
  }
  let winStart = null, winFrames = 0;
  function adapt(now) {  // every ~0.5 s of motion: lower or raise the motion resolution
    if (winStart === null) { winStart = now; winFrames = 0; return; }
    winFrames++;
    if (now - winStart < 500) return;
    const fps = winFrames * 1000 / (now - winStart);
    if (fps < 27 && motionScale > 0.35) motionScale = Math.max(0.35, motionScale * 0.8);
    else if (fps > 50 && motionScale < stillScale) motionScale = Math.min(stillScale, motionScale * 1.15);
    winStart = now; winFrames = 0;
  }
  function draw() {
    resize(moving ? motionScale : stillScale);
    renderer.render(scene, camera);
    dirty = false;
  }
  function loop(now) {
    loopBody(now);
    requestAnimationFrame(loop);
  }
  function loopBody(now) {
    frames++;
    if (playing) {
      if (last !== null) {
        let t = tNow + (now - last) / 1000 * speed;
        if (t >= duration) { t = duration; pause(); }
        applyTime(t);
      }
      last = now;
    }
    const wasMoving = moving;
    moving = playing || orbiting;
    if (moving) adapt(now); else winStart = null;
    if (follow && (dirty || moving)) presets[follow]();
    if (dirty || moving || wasMoving) draw();
  }

  applyTime(0);
  setCamera("MP4 view");
  draw();
  requestAnimationFrame(loop);

  /** For tests and the console: the view's state and controls. */
  window.dualweldView = {
    duration, seamCount: nseam, redSampleCount: redSamples, cameras: Object.keys(presets),
    frameCount: () => frames,
    setTime: t => { pause(); applyTime(t); moving = false; if (follow) presets[follow](); draw(); return tNow; },
    time: () => tNow, play, pause, isPlaying: () => playing, setSpeed: s => { speed = s; },
    setCamera: n => { const ok = setCamera(n); draw(); return ok; },
    motionScale: () => motionScale,
    statusAt, failSpans: () => spans.map(s => s.slice()),
    bodyPoses: t => { kinematics(qposAt(t)); const o = []; for (let b = 0; b < nbody; b++) o.push([...bodyPos(b), ...bodyQuat(b)]); applyTime(tNow); return o; },
    pickAt: (x, y) => {  // canvas pixels, as projectSeam / projectBody give them
      const r = canvas.getBoundingClientRect(); return pick(x + r.left, y + r.top);
    },
    canvasRect: () => { const r = canvas.getBoundingClientRect(); return [r.left, r.top, r.width, r.height]; },
    projectSeam: k => {  // a seam sample's position on the canvas (px), for tests
      const v = new T.Vector3(seamP[3*k], seamP[3*k+1], seamP[3*k+2]).applyMatrix4(seamNode.matrixWorld).project(camera);
      return [(v.x + 1) / 2 * canvas.clientWidth, (1 - v.y) / 2 * canvas.clientHeight];
    },
    failingSeamSamples: () => failIdx.slice(),
    projectBody: name => {  // a body's origin on the canvas (px) at the current time
      const b = M.bodies.findIndex(B => B.name === name);
      if (b < 0) return null;
      const v = new T.Vector3(...bodyPos(b)).project(camera);
      return [(v.x + 1) / 2 * canvas.clientWidth, (1 - v.y) / 2 * canvas.clientHeight];
    },
    drawCalls: () => renderer.info.render.calls,
    three: {scene, renderer, camera},
  };
  document.body.dataset.ready = "1";
})();
