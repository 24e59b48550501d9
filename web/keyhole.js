// The page of `keyhole serve`: draws the scene and state messages of the server's
// WebSocket (see docs/serve-page.md) with three.js, and sends the console's commands.
'use strict';

(function () {
  const $ = (id) => document.getElementById(id);

  // ---- numbers for people: mm, N, degrees ----
  const mm = (v) => (v * 1e3).toFixed(2);
  const vecMm = (v) => v ? v.map(mm).join(', ') + ' mm' : '–';
  const norm = (v) => Math.hypot(v[0], v[1], v[2]);
  const forceVec = (F) => Array.isArray(F) ? F : [F, 0, 0];

  // ---- the shading of the snapshots (render/egl_backend.cpp): Blinn-Phong with a key
  // light above the camera and a fill from the other side, linear colours written
  // sRGB-encoded, so that the page shows the snapshot's colours ----
  const encodeGlsl = `
    vec3 encode(vec3 c) {
      c = clamp(c, 0.0, 1.0);
      return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
    }`;
  const litVs = `
    uniform vec3 u_scale;
    varying vec3 v_world;
    varying vec3 v_normal;
    void main() {
      vec4 w = modelMatrix * vec4(position, 1.0);
      v_world = w.xyz;
      // the inverse transpose of rotation * scale: the rotation of normal / scale^2
      v_normal = mat3(modelMatrix) * (normal / (u_scale * u_scale));
      gl_Position = projectionMatrix * viewMatrix * w;
    }`;
  const litFs = `
    uniform vec3 u_colour;
    uniform float u_flat;
    uniform vec3 u_key;
    uniform vec3 u_fill;
    varying vec3 v_world;
    varying vec3 v_normal;
    ${encodeGlsl}
    void main() {
      if (u_flat > 0.5) { gl_FragColor = vec4(encode(u_colour), 1.0); return; }
      vec3 n = normalize(v_normal);
      vec3 v = normalize(cameraPosition - v_world);
      if (dot(n, v) < 0.0) n = -n;
      vec3 h = normalize(u_key + v);
      float diff = max(dot(n, u_key), 0.0);
      float fill = max(dot(n, u_fill), 0.0);
      float spec = pow(max(dot(n, h), 0.0), 48.0) * step(0.0, diff);
      vec3 c = u_colour * (0.18 + 0.72 * diff + 0.22 * fill) + vec3(0.25 * spec);
      gl_FragColor = vec4(encode(c), 1.0);
    }`;
  const lineVs = `
    attribute vec3 colour;
    varying vec3 v_colour;
    void main() {
      v_colour = colour;
      gl_Position = projectionMatrix * viewMatrix * modelMatrix * vec4(position, 1.0);
    }`;
  const lineFs = `
    varying vec3 v_colour;
    ${encodeGlsl}
    void main() { gl_FragColor = vec4(encode(v_colour), 1.0); }`;

  const lights = { u_key: { value: new THREE.Vector3(0, 0, 1) }, u_fill: { value: new THREE.Vector3(0, 0, 1) } };
  function litMaterial(colour, scale, flat) {
    return new THREE.ShaderMaterial({
      uniforms: {
        u_colour: { value: new THREE.Vector3(colour[0], colour[1], colour[2]) },
        u_scale: { value: new THREE.Vector3(scale[0], scale[1], scale[2]) },
        u_flat: { value: flat ? 1.0 : 0.0 },
        u_key: lights.u_key, u_fill: lights.u_fill,
      },
      vertexShader: litVs, fragmentShader: litFs, side: THREE.DoubleSide,
    });
  }
  const lineMaterial = () => new THREE.ShaderMaterial({ vertexShader: lineVs, fragmentShader: lineFs });

  // the snapshot's strain colour (render::strain_colour): blue compressed, white at
  // rest, red stretched, saturating at +-20 %; strain in per mille
  function strainColour(permille, out, k) {
    const a = Math.max(-1, Math.min(1, permille / 200));
    const f = 1 - Math.abs(a);
    if (a < 0) { out[k] = f; out[k + 1] = f; out[k + 2] = 1; } else { out[k] = 1; out[k + 1] = f; out[k + 2] = f; }
  }

  // ---- the 3-D view ----
  const canvas = $('view');
  let renderer = null;
  try {
    renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  } catch (e) {
    $('message').textContent = 'WebGL is not available: ' + e.message;
  }
  const camera = new THREE.PerspectiveCamera(40, 1, 0.02, 20);
  camera.up.set(0, 0, 1);
  const controls = renderer ? new THREE.OrbitControls(camera, canvas) : null;
  let world = null;  // what the scene message built
  let homeCamera = null;

  function resize() {
    if (!renderer) return;
    const w = canvas.clientWidth, h = canvas.clientHeight;
    if (canvas.width !== Math.floor(w * devicePixelRatio) || canvas.height !== Math.floor(h * devicePixelRatio)) {
      renderer.setPixelRatio(devicePixelRatio);
      renderer.setSize(w, h, false);
      camera.aspect = w / Math.max(h, 1);
      camera.updateProjectionMatrix();
      dirty = true;
    }
  }

  function setCamera(c) {
    camera.position.set(c.position[0], c.position[1], c.position[2]);
    camera.up.set(c.up[0], c.up[1], c.up[2]);
    camera.fov = c.fov_deg;
    // the snapshot's depth range fits its fixed view; orbiting needs more room
    camera.near = Math.max(1e-3, c.near * 0.25);
    camera.far = c.far * 4;
    camera.updateProjectionMatrix();
    if (controls) {
      controls.target.set(c.look_at[0], c.look_at[1], c.look_at[2]);
      controls.update();
    } else {
      camera.lookAt(c.look_at[0], c.look_at[1], c.look_at[2]);
    }
    dirty = true;
  }

  function buildWorld(msg) {
    const scene = new THREE.Scene();
    const bg = msg.background;
    // the background is linear too: encode it as the snapshot does
    const enc = (x) => x <= 0.0031308 ? 12.92 * x : 1.055 * Math.pow(x, 1 / 2.4) - 0.055;
    scene.background = new THREE.Color(enc(bg[0]), enc(bg[1]), enc(bg[2]));
    const geometries = msg.meshes.map((m) => {
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.Float32BufferAttribute(m.positions, 3));
      g.setAttribute('normal', new THREE.Float32BufferAttribute(m.normals, 3));
      g.setIndex(m.indices);
      g.computeBoundingSphere();
      return g;
    });
    const instances = msg.instances.map((inst) => {
      const o = new THREE.Mesh(geometries[inst.mesh], litMaterial(inst.colour, inst.scale, inst.flat));
      o.scale.set(inst.scale[0], inst.scale[1], inst.scale[2]);
      o.matrixAutoUpdate = true;
      scene.add(o);
      return o;
    });
    // the network: one line per spring or anchor, coloured by strain each frame
    let network = null;
    if (msg.network) {
      const n = msg.network;
      const nseg = n.segments.length / 2;
      const pos = new Float32Array(nseg * 6), col = new Float32Array(nseg * 6);
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
      g.setAttribute('colour', new THREE.BufferAttribute(col, 3));
      const lines = new THREE.LineSegments(g, lineMaterial());
      lines.frustumCulled = false;
      scene.add(lines);
      network = { nodes: n.nodes, fixed: n.fixed, segments: n.segments, pos, col, g };
    }
    // the other lines (a fulcrum's ring, the crosses at the target and W)
    const nl = msg.lines.length;
    const linePos = new Float32Array(nl * 6), lineCol = new Float32Array(nl * 6);
    msg.lines.forEach((c, k) => { for (let e = 0; e < 2; ++e) lineCol.set(c, 6 * k + 3 * e); });
    const lg = new THREE.BufferGeometry();
    lg.setAttribute('position', new THREE.BufferAttribute(linePos, 3));
    lg.setAttribute('colour', new THREE.BufferAttribute(lineCol, 3));
    const otherLines = new THREE.LineSegments(lg, lineMaterial());
    otherLines.frustumCulled = false;
    scene.add(otherLines);
    // markers: lit spheres as in the snapshot; the last three are the target, W, the tip
    const sphere = new THREE.SphereBufferGeometry(1, 20, 14);
    const markers = msg.markers.map((m) => {
      const o = new THREE.Mesh(sphere, litMaterial(m.colour, [m.radius, m.radius, m.radius], false));
      o.scale.setScalar(m.radius);
      scene.add(o);
      return o;
    });
    // the tip's trail, accumulated from the tip marker
    const maxTrail = 20000;
    const trailPos = new Float32Array(maxTrail * 3), trailCol = new Float32Array(maxTrail * 3);
    for (let k = 0; k < maxTrail; ++k) trailCol.set(msg.trail_colour, 3 * k);
    const tg = new THREE.BufferGeometry();
    tg.setAttribute('position', new THREE.BufferAttribute(trailPos, 3));
    tg.setAttribute('colour', new THREE.BufferAttribute(trailCol, 3));
    tg.setDrawRange(0, 0);
    const trail = new THREE.Line(tg, lineMaterial());
    trail.frustumCulled = false;
    scene.add(trail);
    // the hand's force in free mode
    const arrow = new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), 0.05, 0xffd040, 0.012, 0.008);
    arrow.visible = false;
    scene.add(arrow);
    // the image's field of view, in the probe's frame about the tip
    let fov = null;
    if (msg.fov) {
      let g;
      if (msg.fov.shape === 'box') {
        const h = msg.fov.half_size;
        g = new THREE.EdgesGeometry(new THREE.BoxBufferGeometry(2 * h[0], 2 * h[1], 2 * h[2]));
      } else {
        const r = msg.fov.range * Math.tan(msg.fov.half_angle_deg * Math.PI / 180);
        const cone = new THREE.ConeBufferGeometry(r, msg.fov.range, 24, 1, true);
        // apex at the origin, opening along +y, then +y turned onto the cone's axis
        cone.translate(0, -msg.fov.range / 2, 0);
        cone.rotateX(Math.PI);
        const a = msg.fov.axis;
        cone.applyQuaternion(new THREE.Quaternion().setFromUnitVectors(
          new THREE.Vector3(0, 1, 0), new THREE.Vector3(a[0], a[1], a[2]).normalize()));
        g = new THREE.EdgesGeometry(cone);
      }
      fov = new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: 0x60c0ff, transparent: true, opacity: 0.6 }));
      fov.userData.instance = msg.fov.frame_instance;
      scene.add(fov);
    }
    const w = { scene, instances, network, linePos, lg, markers, trail: { pos: trailPos, n: 0, max: maxTrail, g: tg },
      arrow, fov, msg };
    for (let k = 0; k + 2 < msg.trail.length; k += 3) addTrail(w, msg.trail[k], msg.trail[k + 1], msg.trail[k + 2]);
    return w;
  }

  function addTrail(w, x, y, z) {
    const t = w.trail;
    if (t.n > 0) {
      const k = 3 * (t.n - 1);
      // a new point only when the tip moved 0.1 mm
      if (Math.hypot(x - t.pos[k], y - t.pos[k + 1], z - t.pos[k + 2]) < 1e-4) return;
    }
    if (t.n === t.max) { t.pos.copyWithin(0, 3 * (t.max / 2)); t.n = t.max / 2; }
    t.pos[3 * t.n] = x; t.pos[3 * t.n + 1] = y; t.pos[3 * t.n + 2] = z;
    ++t.n;
    t.g.setDrawRange(0, t.n);
    t.g.attributes.position.needsUpdate = true;
  }

  function applyView(w, v, state) {
    const p = v.poses;
    w.instances.forEach((o, i) => {
      o.position.set(p[7 * i], p[7 * i + 1], p[7 * i + 2]);
      o.quaternion.set(p[7 * i + 3], p[7 * i + 4], p[7 * i + 5], p[7 * i + 6]);
    });
    if (w.network && v.nodes) {
      const n = w.network, nodes = v.nodes, seg = n.segments;
      for (let k = 0; k < seg.length / 2; ++k) {
        for (let e = 0; e < 2; ++e) {
          const idx = seg[2 * k + e];
          const src = idx < n.nodes ? nodes : n.fixed, j = 3 * (idx < n.nodes ? idx : idx - n.nodes);
          n.pos[6 * k + 3 * e] = src[j]; n.pos[6 * k + 3 * e + 1] = src[j + 1]; n.pos[6 * k + 3 * e + 2] = src[j + 2];
        }
        strainColour(v.strain[k], n.col, 6 * k);
        n.col.copyWithin(6 * k + 3, 6 * k, 6 * k + 3);
      }
      n.g.attributes.position.needsUpdate = true;
      n.g.attributes.colour.needsUpdate = true;
    }
    // no target in free mode: hide its marker and its cross (the last lines but the
    // two of W's cross, as render::build_frame draws them)
    const hasTarget = state.T_d !== null && state.T_d !== undefined;
    if (v.lines.length === w.linePos.length) {
      w.linePos.set(v.lines);
      const nl = w.linePos.length / 6;
      if (!hasTarget && nl >= 5) w.linePos.fill(0, 6 * (nl - 5), 6 * (nl - 2));
      w.lg.attributes.position.needsUpdate = true;
    }
    const m = v.markers, nm = w.markers.length;
    w.markers.forEach((o, k) => o.position.set(m[3 * k], m[3 * k + 1], m[3 * k + 2]));
    if (nm >= 3) w.markers[nm - 3].visible = hasTarget;
    // a click's target waiting to apply is drawn where it would go
    if (aim && nm >= 3) { w.markers[nm - 3].position.copy(aim.p); w.markers[nm - 3].visible = true; }
    const tip = w.markers[nm - 1].position;
    addTrail(w, tip.x, tip.y, tip.z);
    if (w.fov) {
      const frame = w.instances[w.fov.userData.instance];
      w.fov.position.copy(tip);
      w.fov.quaternion.copy(frame.quaternion);
    }
    dirty = true;
  }

  // key and fill lights follow the camera, as in the snapshot
  function updateLights() {
    const fwd = new THREE.Vector3(), right = new THREE.Vector3(), up = new THREE.Vector3();
    camera.getWorldDirection(fwd);
    right.crossVectors(fwd, camera.up);
    if (right.length() < 1e-9) right.set(1, 0, 0);
    right.normalize();
    up.crossVectors(right, fwd);
    lights.u_key.value.copy(fwd).multiplyScalar(-1).addScaledVector(up, 0.8).addScaledVector(right, -0.5).normalize();
    lights.u_fill.value.copy(fwd).multiplyScalar(-1).addScaledVector(up, -0.3).addScaledVector(right, 0.9).normalize();
  }

  // ---- the connection ----
  const params = new URLSearchParams(location.search);
  const token = params.get('token');
  const wsUrl = new URL('ws' + (token ? '?token=' + encodeURIComponent(token) : ''), location.href);
  wsUrl.protocol = location.protocol === 'https:' ? 'wss:' : 'ws:';
  let ws = null;
  let nextId = 1;
  const pending = new Map();  // id -> what to do with the reply
  let hello = null, state = null, haveControl = false;
  let drawnFrame = -1, newFrame = null, plotsDirty = false;
  let dirty = true;

  function send(cmd, onReply) {
    if (!ws || ws.readyState !== WebSocket.OPEN) return;
    const id = nextId++;
    pending.set(id, { cmd, onReply });
    ws.send(JSON.stringify({ id, cmd }));
  }

  function connect() {
    ws = new WebSocket(wsUrl.href);
    ws.onopen = () => { $('connection').textContent = 'connected'; };
    ws.onclose = () => {
      $('connection').textContent = 'disconnected';
      setTimeout(connect, 2000);
    };
    ws.onmessage = (ev) => {
      let msg;
      try { msg = JSON.parse(ev.data); } catch (e) { return; }
      if (msg.type === 'hello') onHello(msg);
      else if (msg.type === 'scene') onScene(msg);
      else if (msg.type === 'state') onState(msg);
      else if (msg.type === 'reply') onReply(msg);
      else if (msg.type === 'control') setControl(!!msg.control, !!msg.free);
    };
  }

  function fillSelect(sel, names) {
    sel.innerHTML = '';
    (names || []).forEach((n) => {
      const o = document.createElement('option');
      o.value = o.textContent = n;
      sel.appendChild(o);
    });
  }

  function onHello(msg) {
    hello = msg;
    fillSelect($('controller'), msg.controllers);
    fillSelect($('estimator'), msg.estimators);
    fillSelect($('trial'), msg.trials);
    if (msg.controller) $('controller').value = msg.controller;
    if (msg.estimator) $('estimator').value = msg.estimator;
    if (msg.trial) $('trial').value = msg.trial;
    document.title = 'keyhole · ' + (msg.trial || '');
    setControl(!!msg.control);
  }

  // free: nobody controls the trial (the controlling page closed)
  function setControl(c, free) {
    haveControl = c;
    $('control-text').textContent = c ? 'you control the trial'
      : free ? 'watching (nobody controls: take control)' : 'watching (another page controls)';
    $('take-control').hidden = c;
    document.querySelectorAll('#panel button, #panel select, #panel input').forEach((el) => {
      if (el.id !== 'take-control' && el.id !== 'home-view' && el.id !== 'clear-trail') el.disabled = !c;
    });
    $('banner-reset').disabled = !c;
  }

  function onScene(msg) {
    if (!renderer) return;
    if (world) world.scene.traverse((o) => { if (o.geometry) o.geometry.dispose(); if (o.material) o.material.dispose(); });
    world = buildWorld(msg);
    // the first scene sets the view; a reset keeps where the user looks from
    if (!homeCamera) setCamera(msg.camera);
    homeCamera = msg.camera;
    plots.clear();
    if (state && state.view) applyView(world, state.view, state);
  }

  function onReply(msg) {
    const p = pending.get(msg.id);
    pending.delete(msg.id);
    if (!msg.ok) $('message').textContent = (p ? p.cmd + ': ' : '') + (msg.error || 'refused');
    else $('message').textContent = '';
    if (msg.control !== undefined && typeof msg.control === 'boolean') setControl(msg.control);
    if (p && p.onReply) p.onReply(msg);
  }

  function onState(msg) {
    const prev = state;
    state = msg;
    if (world && msg.view) applyView(world, msg.view, msg);
    trackTip(msg.t);
    updatePush();
    newFrame = msg.frame;
    if (prev && msg.t < prev.t) plots.clear();  // a reset
    plots.add(msg);
    plotsDirty = true;
    showState(msg);
  }

  function showState(s) {
    const F = forceVec(s.F);
    $('r-t').textContent = s.t.toFixed(3) + ' s';
    $('r-mode').textContent = s.mode + (s.paused ? ' (paused)' : '');
    $('r-e').textContent = s.e === null || s.e === undefined ? '–' : mm(s.e) + ' mm';
    $('r-F').textContent = norm(F).toFixed(3) + ' N';
    $('r-T').textContent = vecMm(s.T);
    $('r-Td').textContent = s.T_d ? vecMm(s.T_d) : 'none (free mode)';
    $('r-W').textContent = vecMm(s.W);
    $('r-Fv').textContent = F.map((f) => f.toFixed(3)).join(', ') + ' N';
    $('r-q').textContent = s.q ? s.q.map((a) => (a * 180 / Math.PI).toFixed(1)).join(', ') + ' °' : '–';
    $('r-J').textContent = s.J_hat ? s.J_hat.map((j) => j.toFixed(2)).join(' ') : '–';
    $('r-speed').textContent = (s.speed !== undefined ? s.speed + '×' : '–');
    document.querySelectorAll('button.mode').forEach((b) => b.classList.toggle('active', b.dataset.mode === s.mode));
    // the session starts paused at t = 0: Run starts its clock
    $('pause').textContent = s.paused ? (s.t === 0 ? 'Run' : 'Resume') : 'Pause';
    const st = $('status');
    st.classList.toggle('stopped', !!s.stopped);
    st.dataset.converged = String(!!s.converged && !s.stopped);
    st.textContent = s.stopped ? 'stopped' : s.converged ? 'converged'
      : s.mode === 'adjust' ? 'moving' : s.mode;
    const banner = $('banner');
    if (s.stopped) {
      $('banner-text').textContent = 'The trial has stopped: ' + s.stopped + '.';
      banner.hidden = false;
    } else {
      banner.hidden = true;
    }
    const sp = $('speed');
    if (s.speed !== undefined && document.activeElement !== sp) {
      const v = String(s.speed);
      if ([...sp.options].some((o) => o.value === v)) sp.value = v;
    }
  }

  // ---- live plots: tip error and |F| against time, J_hat's entries; own code ----
  const plots = (function () {
    const span = 20;  // s shown
    const M = 58;     // px left and right of the plot, for the axes' labels
    const rows = [];  // [t, e_mm, F_N, J...]
    function clear() { rows.length = 0; }
    function add(s) {
      const F = forceVec(s.F);
      rows.push([s.t, s.e === null || s.e === undefined ? NaN : s.e * 1e3, norm(F)].concat(s.J_hat || []));
      while (rows.length > 2 && rows[0][0] < s.t - span) rows.shift();
    }
    function axes(ctx, w, h, t0, t1, lo, hi, right) {
      ctx.strokeStyle = '#3a3e48';
      ctx.fillStyle = '#9aa0aa';
      ctx.font = '10px sans-serif';
      ctx.lineWidth = 1;
      for (let k = 0; k <= 4; ++k) {
        const y = 6 + (h - 22) * k / 4;
        if (!right) { ctx.beginPath(); ctx.moveTo(M, y); ctx.lineTo(w - M, y); ctx.stroke(); }
        const v = hi - (hi - lo) * k / 4;
        ctx.textAlign = right ? 'left' : 'right';
        // the units are in the plot's title: the labels stay narrow
        ctx.fillText(+v.toPrecision(3) + '', right ? w - M + 3 : M - 3, y + 3);
      }
      if (!right) {
        ctx.textAlign = 'center';
        ctx.fillText(t0.toFixed(1) + ' s', M + 12, h - 3);
        ctx.fillText(t1.toFixed(1) + ' s', w - M - 12, h - 3);
      }
    }
    function series(ctx, w, h, t0, t1, lo, hi, col, colour) {
      ctx.strokeStyle = colour;
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      let pen = false;
      for (const r of rows) {
        const v = r[col];
        if (!isFinite(v)) { pen = false; continue; }
        const x = M + (w - 2 * M) * (r[0] - t0) / Math.max(t1 - t0, 1e-9);
        const y = 6 + (h - 22) * (hi - v) / Math.max(hi - lo, 1e-12);
        if (pen) ctx.lineTo(x, y); else ctx.moveTo(x, y);
        pen = true;
      }
      ctx.stroke();
    }
    function range(cols) {
      let lo = Infinity, hi = -Infinity;
      for (const r of rows) for (const c of cols) if (isFinite(r[c])) { lo = Math.min(lo, r[c]); hi = Math.max(hi, r[c]); }
      if (!isFinite(lo)) return [0, 1];
      if (hi - lo < 1e-9) { lo -= 0.5; hi += 0.5; }
      const pad = 0.05 * (hi - lo);
      return [lo - pad, hi + pad];
    }
    const jColours = ['#ff6060', '#ffb040', '#ffe060', '#60ff80', '#40e0d0', '#60a0ff', '#b080ff', '#ff80d0', '#e0e0e0'];
    $('j-key').innerHTML = jColours.map((c, k) => `<span style="color:${c}">${Math.floor(k / 3) + 1}${k % 3 + 1}</span>`).join(' ');
    function draw() {
      if (rows.length < 2) return;
      const t1 = rows[rows.length - 1][0], t0 = Math.max(rows[0][0], t1 - span);
      const ce = $('plot-e'), cj = $('plot-j');
      let ctx = ce.getContext('2d');
      ctx.clearRect(0, 0, ce.width, ce.height);
      const [elo, ehi] = range([1]);
      const [flo, fhi] = range([2]);
      const e0 = Math.min(0, elo), f0 = Math.min(0, flo);
      axes(ctx, ce.width, ce.height, t0, t1, e0, ehi, false);
      axes(ctx, ce.width, ce.height, t0, t1, f0, fhi, true);
      series(ctx, ce.width, ce.height, t0, t1, e0, ehi, 1, '#ff5050');
      series(ctx, ce.width, ce.height, t0, t1, f0, fhi, 2, '#50b0ff');
      ctx = cj.getContext('2d');
      ctx.clearRect(0, 0, cj.width, cj.height);
      if (rows[0].length < 12) return;
      const cols = [3, 4, 5, 6, 7, 8, 9, 10, 11];
      const [jlo, jhi] = range(cols);
      axes(ctx, cj.width, cj.height, t0, t1, jlo, jhi, false);
      cols.forEach((c, k) => series(ctx, cj.width, cj.height, t0, t1, jlo, jhi, c, jColours[k]));
    }
    return { clear, add, draw };
  })();

  // ---- pointing in the view: a target in adjust, a hand's push in free ----
  const raycaster = new THREE.Raycaster();
  function ray(ev) {
    const r = canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(((ev.clientX - r.left) / r.width) * 2 - 1, -((ev.clientY - r.top) / r.height) * 2 + 1);
    raycaster.setFromCamera(ndc, camera);
    return raycaster.ray;
  }
  function tipPosition() {
    if (!state) return null;
    return new THREE.Vector3(state.T[0], state.T[1], state.T[2]);
  }
  // where the pointer's ray meets the plane through `at` (default: the tip) facing
  // the camera
  function onTipPlane(ev, at) {
    const through = at || tipPosition();
    if (!through) return null;
    const n = new THREE.Vector3();
    camera.getWorldDirection(n);
    const plane = new THREE.Plane().setFromNormalAndCoplanarPoint(n, through);
    const p = new THREE.Vector3();
    return ray(ev).intersectPlane(plane, p) ? p : null;
  }
  // the hand: the console's push is a force at the shaft's end, so the hand is a
  // spring and damper pulling that end towards where the pointer has carried it (the
  // end at the press plus the pointer's way since, on the plane through the point
  // pressed, facing the camera). Stiffer, or sent less often, and the loop through
  // the server (about 0.1 s) rings.
  const kHandStiffness = 40;   // N/m: the pointer 25 mm away pulls with 1 N
  const kHandDamping = 8;      // N s/m, on the tip's velocity
  const kHandMax = 20;         // N
  let drag = null;  // {kind: 'push'|'target', x0, y0, moved, ...}
  // a click's target before it applies: {p, ok} (the server's rule: hello.aim)
  let aim = null;
  // why the server would refuse a target at p (Session::aim_refusal's rule), or ''
  function aimRefusal(p) {
    const rule = hello && hello.aim, tip = tipPosition();
    if (!rule || !tip) return '';
    const d = p.distanceTo(tip);
    if (!(d <= rule.reach)) return `beyond the reach: ${mm(d)} mm from the tip (at most ${mm(rule.reach)} mm)`;
    const g = rule.region;
    if (!g) return '';
    const r = p.clone().sub(new THREE.Vector3(...g.entry)), ax = new THREE.Vector3(...g.axis);
    const along = r.dot(ax);
    if (along < 0) return `before the orifice's entry by ${mm(-along)} mm`;
    const across = r.addScaledVector(ax, -along).length();
    if (g.radius > 0 && across > g.radius) return `outside the orifice's region: ${mm(across)} mm from its axis (at most ${mm(g.radius)} mm)`;
    return '';
  }
  function targetMarker() { return world ? world.markers[world.markers.length - 3] : null; }
  function showAim(p) {
    const why = aimRefusal(p), tip = tipPosition();
    aim = { p: p.clone(), ok: why === '' };
    const m = targetMarker();
    if (m) { m.position.copy(p); m.visible = true; dirty = true; }
    $('aim').hidden = false;
    $('aim').dataset.ok = String(aim.ok);
    $('aim-text').textContent = aim.ok ? `target ${mm(p.distanceTo(tip))} mm from the tip` : `refused: ${why}`;
    $('aim-apply').disabled = !aim.ok || !haveControl;
  }
  function hideAim() {
    aim = null;
    $('aim').hidden = true;
    if (world && state && state.view) applyView(world, state.view, state);
    dirty = true;
  }
  function applyAim() {
    if (!aim || !aim.ok) return;
    const p = aim.p;
    hideAim();
    moveTip(p.clone().sub(tipPosition()));
  }
  let lastPush = 0;

  // the shaft's end: the physical tip (the kinematic plant's T moves apart from it)
  function shaftEnd() {
    const inst = world.msg.instrument, f = world.instances[inst.frame_instance];
    const p = new THREE.Vector3(inst.tip_local[0], inst.tip_local[1], inst.tip_local[2]);
    return p.applyQuaternion(f.quaternion).add(f.position);
  }

  // the end's velocity from each new state (trial time, smoothed)
  function trackTip(t) {
    if (!drag || drag.kind !== 'push' || !world) return;
    const end = shaftEnd();
    if (drag.lastT !== null && t > drag.lastT) drag.v.lerp(end.clone().sub(drag.lastEnd).divideScalar(t - drag.lastT), 0.5);
    drag.lastEnd = end;
    drag.lastT = t;
  }

  // the hand's force now, sent at most once per state (30 a second)
  function updatePush() {
    if (!drag || drag.kind !== 'push' || !world) return;
    const want = drag.end0.clone().add(drag.pointer).sub(drag.grab);
    const end = shaftEnd();
    const F = want.sub(end).multiplyScalar(kHandStiffness).addScaledVector(drag.v, -kHandDamping);
    if (F.length() > kHandMax) F.setLength(kHandMax);
    showArrow(end, F);
    const now = performance.now();
    if (now - lastPush > 30) {
      lastPush = now;
      send(`push ${F.x.toFixed(3)} ${F.y.toFixed(3)} ${F.z.toFixed(3)}`);
    }
  }

  // where the pointer touches the probe, or null
  function probePoint(ev) {
    if (!world || !world.instances[6]) return null;
    ray(ev);
    const hits = raycaster.intersectObject(world.instances[6]);
    return hits.length ? hits[0].point : null;
  }

  canvas.addEventListener('pointerdown', (ev) => {
    if (ev.button !== 0 || !state || !haveControl) return;
    const grab = state.mode === 'free' ? (probePoint(ev) || (ev.shiftKey ? onTipPlane(ev) : null)) : null;
    if (grab) {
      drag = { kind: 'push', x0: ev.clientX, y0: ev.clientY, moved: false, grab: grab.clone(), pointer: grab.clone(),
        end0: shaftEnd(), lastEnd: shaftEnd(), lastT: null, v: new THREE.Vector3() };
      if (controls) controls.enabled = false;
      canvas.setPointerCapture(ev.pointerId);
    } else if (state.mode === 'adjust') {
      // a click sets the target; a drag with shift moves a ghost of it, sent on release
      drag = { kind: 'target', x0: ev.clientX, y0: ev.clientY, moved: false, shift: ev.shiftKey };
      if (ev.shiftKey && controls) controls.enabled = false;
    }
  });
  canvas.addEventListener('pointermove', (ev) => {
    if (!drag) return;
    if (Math.hypot(ev.clientX - drag.x0, ev.clientY - drag.y0) > 4) drag.moved = true;
    if (drag.kind === 'push') {
      const p = onTipPlane(ev, drag.grab);
      if (!p) return;
      drag.pointer = p;
      updatePush();
    } else if (drag.kind === 'target' && drag.shift) {
      const p = onTipPlane(ev);
      if (p) showAim(p);
    }
  });
  function endDrag(ev) {
    if (!drag) return;
    const d = drag;
    drag = null;
    if (controls) controls.enabled = true;
    if (d.kind === 'push') {
      send('push 0 0 0');
      if (world) { world.arrow.visible = false; dirty = true; }
    } else if (d.kind === 'target' && (!d.moved || d.shift)) {
      // shown first, applied by the button (or Enter), dropped by Cancel (or Escape)
      const p = onTipPlane(ev);
      if (p) showAim(p);
    }
  }
  canvas.addEventListener('pointerup', endDrag);
  canvas.addEventListener('pointercancel', endDrag);

  function showArrow(tip, F) {
    if (!world) return;
    const len = F.length();
    world.arrow.visible = len > 1e-6;
    if (!world.arrow.visible) return;
    world.arrow.position.copy(tip);
    world.arrow.setDirection(F.clone().normalize());
    world.arrow.setLength(0.01 + 2 * len / kHandStiffness, 0.012, 0.008);
    dirty = true;
  }

  // the console's `move DX DY DZ`: the tip's target this far (m) from where it is
  function moveTip(d) {
    send(`move ${d.x.toFixed(6)} ${d.y.toFixed(6)} ${d.z.toFixed(6)}`);
  }

  // ---- the controls ----
  document.querySelectorAll('button.mode').forEach((b) => b.addEventListener('click', () => send('mode ' + b.dataset.mode)));
  $('target-form').addEventListener('submit', (ev) => {
    ev.preventDefault();
    const v = ['dx', 'dy', 'dz'].map((id) => Number($(id).value));
    if (v.some((x) => !isFinite(x))) { $('message').textContent = 'the displacement needs three numbers (mm)'; return; }
    const go = () => moveTip(new THREE.Vector3(v[0] * 1e-3, v[1] * 1e-3, v[2] * 1e-3));
    // a target is an adjust-mode command: switch first when needed
    if (state && state.mode !== 'adjust') send('mode adjust', (r) => { if (r.ok) go(); });
    else go();
  });
  $('pause').addEventListener('click', () => send(state && state.paused ? 'resume' : 'pause'));
  $('undo').addEventListener('click', () => send('undo'));
  $('aim-apply').addEventListener('click', applyAim);
  $('aim-cancel').addEventListener('click', hideAim);
  window.addEventListener('keydown', (ev) => {
    if (!aim || ev.target.tagName === 'INPUT') return;
    if (ev.key === 'Enter') { ev.preventDefault(); applyAim(); }
    else if (ev.key === 'Escape') { ev.preventDefault(); hideAim(); }
  });
  $('step').addEventListener('click', () => send('step ' + Math.max(1, Math.floor(Number($('step-n').value) || 1))));
  $('speed').addEventListener('change', () => send('speed ' + $('speed').value));
  const reset = () => send('reset', (r) => { if (r.ok && world) { world.trail.n = 0; world.trail.g.setDrawRange(0, 0); } });
  $('reset').addEventListener('click', reset);
  $('banner-reset').addEventListener('click', reset);
  $('controller').addEventListener('change', () => send('controller ' + $('controller').value));
  $('estimator').addEventListener('change', () => send('estimator ' + $('estimator').value));
  $('trial').addEventListener('change', () => send('trial ' + $('trial').value));
  $('take-control').addEventListener('click', () => send('control', (r) => { if (r.ok) setControl(true); }));
  $('clear-trail').addEventListener('click', () => { if (world) { world.trail.n = 0; world.trail.g.setDrawRange(0, 0); dirty = true; } });
  $('home-view').addEventListener('click', () => { if (homeCamera) setCamera(homeCamera); });
  $('snapshot').addEventListener('click', () => send('snapshot', (r) => {
    const data = r.png;
    if (!r.ok || !data) return;
    lastSnapshot = data;
    const a = document.createElement('a');
    a.href = 'data:image/png;base64,' + data;
    a.download = (r.file || `keyhole_${state ? state.t.toFixed(2) : 0}s.png`).split('/').pop();
    document.body.appendChild(a);
    a.click();
    a.remove();
  }));
  if (controls) controls.addEventListener('change', () => { dirty = true; });
  window.addEventListener('resize', () => { dirty = true; });

  // ---- the loop: draw, then echo the frame drawn (the server's latency figure) ----
  let frames = 0, framesDrawn = 0, fpsStart = performance.now();
  let lastSnapshot = null;
  function loop() {
    requestAnimationFrame(loop);
    resize();
    if (renderer && world && (dirty || newFrame !== null)) {
      updateLights();
      renderer.render(world.scene, camera);
      dirty = false;
      ++frames;
      ++framesDrawn;
    }
    if (newFrame !== null && newFrame !== drawnFrame && ws && ws.readyState === WebSocket.OPEN) {
      drawnFrame = newFrame;
      ws.send(JSON.stringify({ id: nextId++, echo: newFrame }));
    }
    newFrame = null;
    // the plots only when a state came in (they cost about as much as the 3-D view)
    if (plotsDirty) {
      plots.draw();
      plotsDirty = false;
    }
    const now = performance.now();
    if (now - fpsStart > 1000) {
      $('r-fps').textContent = (frames * 1000 / (now - fpsStart)).toFixed(0) + ' fps';
      frames = 0;
      fpsStart = now;
    }
  }

  // what a test reads (tests/serve/test_browser.py): where things are drawn, in CSS
  // px of the canvas, the last messages, and a command's reply
  window.keyhole = {
    project(p) {
      const v = new THREE.Vector3(p[0], p[1], p[2]).project(camera);
      return [(v.x + 1) / 2 * canvas.clientWidth, (1 - v.y) / 2 * canvas.clientHeight];
    },
    // the instance drawn frontmost at canvas pixel (x, y), or -1 (markers, lines: -1)
    front(x, y) {
      if (!world) return -1;
      const ndc = new THREE.Vector2(2 * x / canvas.clientWidth - 1, 1 - 2 * y / canvas.clientHeight);
      raycaster.setFromCamera(ndc, camera);
      const hits = raycaster.intersectObjects(world.scene.children.filter((o) => o.isMesh), false);
      return hits.length ? world.instances.indexOf(hits[0].object) : -1;
    },
    // a point `up` metres above the tip on the plane through it facing the camera
    aboveTip(up) {
      const tip = tipPosition(), n = new THREE.Vector3();
      camera.getWorldDirection(n);
      const u = camera.up.clone().addScaledVector(n, -camera.up.dot(n)).normalize();
      return tip.addScaledVector(u, up).toArray();
    },
    shaftEnd: () => shaftEnd().toArray(),
    // while the hand holds the probe: where it pulls the shaft's end to
    handTarget: () => drag && drag.kind === 'push' ? drag.end0.clone().add(drag.pointer).sub(drag.grab).toArray() : null,
    command: (cmd) => new Promise((resolve) => send(cmd, resolve)),
    state: () => state,
    hello: () => hello,
    scene: () => world && world.msg,
    lastSnapshot: () => lastSnapshot,
    // the click's target waiting to apply: {p, ok, text} or null
    aim: () => aim && { p: aim.p.toArray(), ok: aim.ok, text: $('aim-text').textContent },
    webgl: () => !!renderer,
    framesDrawn: () => framesDrawn,
  };

  connect();
  requestAnimationFrame(loop);
})();
