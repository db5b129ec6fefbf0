/*
 * Offline mesh viewer for the benchmark reports (plain WebGL 1, no libraries).
 *
 * Markup written by benchmarks/viewer.py, per figure:
 *   div.mv-figure[data-mv-figure]
 *     script.mv-frame (application/json): {"center": [x, y, z], "radius": r}
 *     figure.mv-view, one per view:
 *       canvas.mv-canvas[data-size]
 *       img.mv-poster (optional): a static picture, shown until WebGL draws
 *         the view and kept in place of the canvas where WebGL is missing
 *       script.mv-mesh (application/json): the mesh payload (base64 float32
 *         positions, base64 uint32 indices, counts, "empty" for no surface)
 *       figcaption
 *
 * All views of one figure share one camera: dragging any of them orbits all of
 * them.  Browsers cap the number of live WebGL contexts per page (Chromium keeps
 * about 16), so a long report cannot give every view its own context.  Instead a
 * single hidden WebGL canvas renders each view in turn and the image is copied
 * into the visible canvas with a 2D context.
 *
 * After the first frame of every view the number of pixels that differ from the
 * background is stored in canvas.dataset.drawnPixels (placeholders carry 0).
 * Once every view on the page has been handled, <html> gets data-viewers-drawn
 * (views with at least one drawn pixel), data-viewers-total (all views, the
 * "no surface" placeholders included) and data-viewers-empty; without WebGL it
 * also gets data-viewers-error="no webgl" and text in place of the pictures.
 */
(function () {
  "use strict";

  var BACKGROUND = [0.94, 0.94, 0.94];
  var BASE_COLOUR = [0.55, 0.66, 0.80];
  var FOV_Y = 30 * Math.PI / 180;
  var START_YAW = -0.6;      // radians around +y; 0 looks at the object's front (+z)
  var START_PITCH = 0.42;    // radians of elevation
  var MAX_PITCH = 1.55;

  var VERTEX_SHADER = [
    "attribute vec3 aPosition;",
    "attribute vec3 aNormal;",
    "uniform mat4 uModelView;",
    "uniform mat4 uProjection;",
    "varying vec3 vNormal;",
    "void main() {",
    "  vNormal = (uModelView * vec4(aNormal, 0.0)).xyz;",
    "  gl_Position = uProjection * uModelView * vec4(aPosition, 1.0);",
    "}"
  ].join("\n");

  // headlight: the light sits at the eye, so brightness is |n . view direction|;
  // the absolute value lights both sides, since reconstructions may be inside out
  var FRAGMENT_SHADER = [
    "precision mediump float;",
    "uniform vec3 uColour;",
    "varying vec3 vNormal;",
    "void main() {",
    "  float lambert = abs(normalize(vNormal).z);",
    "  gl_FragColor = vec4(uColour * (0.22 + 0.78 * lambert), 1.0);",
    "}"
  ].join("\n");

  var renderer = null;       // shared WebGL state, created on first use
  var rendererFailed = false;
  var pageViews = [];        // every view found on the page
  var started = false;

  /* ---------- small helpers ---------- */

  function decodeBase64(text) {
    var raw = window.atob(text || "");
    var bytes = new Uint8Array(raw.length);
    for (var i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
    return bytes.buffer;
  }

  function readJson(element) {
    if (!element) return null;
    try {
      return JSON.parse(element.textContent);
    } catch (err) {
      console.warn("mesh viewer: unreadable data block", err);
      return null;
    }
  }

  function placeholder(canvas, text) {
    // same outer size as the canvas with its 1px border
    var size = (Number(canvas.getAttribute("data-size")) || canvas.clientWidth || 220) + 2;
    var box = document.createElement("div");
    box.className = "mv-placeholder";
    box.textContent = text;
    box.dataset.drawnPixels = "0";
    box.style.cssText = "display:flex;align-items:center;justify-content:center;" +
      "width:" + size + "px;height:" + size + "px;background:#f0f0f0;color:#777;" +
      "font:13px sans-serif;border:1px dashed #bbb;box-sizing:border-box;text-align:center;";
    canvas.parentNode.replaceChild(box, canvas);
    return box;
  }

  // 4x4 matrices, column-major as WebGL expects
  function perspective(fovY, aspect, near, far) {
    var f = 1 / Math.tan(fovY / 2), nf = 1 / (near - far);
    return new Float32Array([
      f / aspect, 0, 0, 0,
      0, f, 0, 0,
      0, 0, (far + near) * nf, -1,
      0, 0, 2 * far * near * nf, 0
    ]);
  }

  // eye = translate(0, 0, -distance) * rotateX(pitch) * rotateY(yaw) * translate(-center)
  function modelView(camera, center) {
    var cy = Math.cos(camera.yaw), sy = Math.sin(camera.yaw);
    var cp = Math.cos(camera.pitch), sp = Math.sin(camera.pitch);
    // rows of the rotation R = Rx(pitch) * Ry(yaw)
    var r00 = cy, r01 = 0, r02 = sy;
    var r10 = sp * sy, r11 = cp, r12 = -sp * cy;
    var r20 = -cp * sy, r21 = sp, r22 = cp * cy;
    var tx = -(r00 * center[0] + r01 * center[1] + r02 * center[2]);
    var ty = -(r10 * center[0] + r11 * center[1] + r12 * center[2]);
    var tz = -(r20 * center[0] + r21 * center[1] + r22 * center[2]) - camera.distance;
    return new Float32Array([
      r00, r10, r20, 0,
      r01, r11, r21, 0,
      r02, r12, r22, 0,
      tx, ty, tz, 1
    ]);
  }

  // one vertex per triangle corner, each with its face normal (flat shading,
  // and WebGL 1 needs no 32-bit index extension for drawArrays)
  function flatGeometry(payload) {
    var positions = new Float32Array(decodeBase64(payload.positions));
    var indices = new Uint32Array(decodeBase64(payload.indices));
    var faceCount = Math.floor(indices.length / 3);
    var outPos = new Float32Array(faceCount * 9);
    var outNrm = new Float32Array(faceCount * 9);
    for (var f = 0; f < faceCount; f++) {
      var a = indices[3 * f] * 3, b = indices[3 * f + 1] * 3, c = indices[3 * f + 2] * 3;
      var ux = positions[b] - positions[a], uy = positions[b + 1] - positions[a + 1], uz = positions[b + 2] - positions[a + 2];
      var vx = positions[c] - positions[a], vy = positions[c + 1] - positions[a + 1], vz = positions[c + 2] - positions[a + 2];
      var nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
      var len = Math.sqrt(nx * nx + ny * ny + nz * nz) || 1;
      nx /= len; ny /= len; nz /= len;
      var corners = [a, b, c];
      for (var k = 0; k < 3; k++) {
        var o = f * 9 + k * 3, p = corners[k];
        outPos[o] = positions[p]; outPos[o + 1] = positions[p + 1]; outPos[o + 2] = positions[p + 2];
        outNrm[o] = nx; outNrm[o + 1] = ny; outNrm[o + 2] = nz;
      }
    }
    return { positions: outPos, normals: outNrm, vertexCount: faceCount * 3 };
  }

  /* ---------- the shared renderer ---------- */

  function compile(gl, type, source) {
    var shader = gl.createShader(type);
    gl.shaderSource(shader, source);
    gl.compileShader(shader);
    if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS) && !gl.isContextLost()) {
      throw new Error("mesh viewer: shader does not compile: " + gl.getShaderInfoLog(shader));
    }
    return shader;
  }

  function setUpProgram(state) {
    var gl = state.gl;
    var program = gl.createProgram();
    gl.attachShader(program, compile(gl, gl.VERTEX_SHADER, VERTEX_SHADER));
    gl.attachShader(program, compile(gl, gl.FRAGMENT_SHADER, FRAGMENT_SHADER));
    gl.linkProgram(program);
    if (!gl.getProgramParameter(program, gl.LINK_STATUS) && !gl.isContextLost()) {
      throw new Error("mesh viewer: shader program does not link: " + gl.getProgramInfoLog(program));
    }
    state.program = program;
    state.aPosition = gl.getAttribLocation(program, "aPosition");
    state.aNormal = gl.getAttribLocation(program, "aNormal");
    state.uModelView = gl.getUniformLocation(program, "uModelView");
    state.uProjection = gl.getUniformLocation(program, "uProjection");
    state.uColour = gl.getUniformLocation(program, "uColour");
    state.generation += 1;   // buffers of an earlier (lost) context are stale
  }

  function getRenderer() {
    if (renderer || rendererFailed) return renderer;
    var canvas = document.createElement("canvas");
    canvas.width = 1;
    canvas.height = 1;
    var options = { antialias: true, preserveDrawingBuffer: true, alpha: false, depth: true };
    var gl = null;
    try {
      gl = canvas.getContext("webgl", options) || canvas.getContext("experimental-webgl", options);
    } catch (err) {
      gl = null;
    }
    if (!gl) {
      rendererFailed = true;
      return null;
    }
    var state = { canvas: canvas, gl: gl, generation: 0 };
    setUpProgram(state);
    canvas.addEventListener("webglcontextlost", function (event) { event.preventDefault(); }, false);
    canvas.addEventListener("webglcontextrestored", function () {
      setUpProgram(state);
      pageViews.forEach(function (view) { if (view.geometry) view.figure.requestDraw(); });
    }, false);
    renderer = state;
    return renderer;
  }

  function uploadGeometry(state, view) {
    var gl = state.gl;
    if (view.buffers && view.buffers.generation === state.generation) return view.buffers;
    var position = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, position);
    gl.bufferData(gl.ARRAY_BUFFER, view.geometry.positions, gl.STATIC_DRAW);
    var normal = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, normal);
    gl.bufferData(gl.ARRAY_BUFFER, view.geometry.normals, gl.STATIC_DRAW);
    view.buffers = { position: position, normal: normal, generation: state.generation };
    return view.buffers;
  }

  function countDrawnPixels(gl, width, height) {
    var pixels = new Uint8Array(width * height * 4);
    gl.readPixels(0, 0, width, height, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
    var bg = BACKGROUND.map(function (v) { return Math.round(v * 255); });
    var count = 0;
    for (var i = 0; i < pixels.length; i += 4) {
      if (Math.abs(pixels[i] - bg[0]) > 3 || Math.abs(pixels[i + 1] - bg[1]) > 3 ||
          Math.abs(pixels[i + 2] - bg[2]) > 3) count++;
    }
    return count;
  }

  // renders one view into the shared canvas, copies it out; returns the pixel
  // count when asked to, otherwise -1
  function renderView(view, countPixels) {
    var state = getRenderer();
    if (!state) return -1;
    var gl = state.gl;
    if (gl.isContextLost()) return -1;
    var width = view.canvas.width, height = view.canvas.height;
    if (state.canvas.width < width || state.canvas.height < height) {
      state.canvas.width = Math.max(state.canvas.width, width);
      state.canvas.height = Math.max(state.canvas.height, height);
    }
    var buffers = uploadGeometry(state, view);
    var frame = view.figure.frame, camera = view.figure.camera;
    var radius = frame.radius;
    var near = Math.max(camera.distance - 2 * radius, camera.distance * 0.01);
    var far = camera.distance + 2 * radius;

    gl.viewport(0, 0, width, height);
    gl.enable(gl.SCISSOR_TEST);
    gl.scissor(0, 0, width, height);
    gl.clearColor(BACKGROUND[0], BACKGROUND[1], BACKGROUND[2], 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.disable(gl.CULL_FACE);
    gl.useProgram(state.program);
    gl.uniformMatrix4fv(state.uProjection, false, perspective(FOV_Y, width / height, near, far));
    gl.uniformMatrix4fv(state.uModelView, false, modelView(camera, frame.center));
    gl.uniform3fv(state.uColour, BASE_COLOUR);
    gl.bindBuffer(gl.ARRAY_BUFFER, buffers.position);
    gl.enableVertexAttribArray(state.aPosition);
    gl.vertexAttribPointer(state.aPosition, 3, gl.FLOAT, false, 0, 0);
    gl.bindBuffer(gl.ARRAY_BUFFER, buffers.normal);
    gl.enableVertexAttribArray(state.aNormal);
    gl.vertexAttribPointer(state.aNormal, 3, gl.FLOAT, false, 0, 0);
    gl.drawArrays(gl.TRIANGLES, 0, view.geometry.vertexCount);
    gl.disable(gl.SCISSOR_TEST);

    var drawn = countPixels ? countDrawnPixels(gl, width, height) : -1;
    // the drawing sits in the bottom-left corner of the shared buffer
    view.context2d.drawImage(state.canvas, 0, state.canvas.height - height, width, height,
                             0, 0, width, height);
    return drawn;
  }

  /* ---------- figures and interaction ---------- */

  function Figure(element) {
    var frame = readJson(element.querySelector("script.mv-frame")) || {};
    this.element = element;
    this.frame = {
      center: frame.center || [0, 0, 0],
      radius: frame.radius > 0 ? frame.radius : 1
    };
    this.views = [];
    this.pending = false;
    this.camera = {};
    this.resetCamera();
  }

  Figure.prototype.resetCamera = function () {
    this.camera.yaw = START_YAW;
    this.camera.pitch = START_PITCH;
    this.camera.distance = 1.08 * this.frame.radius / Math.sin(FOV_Y / 2);
  };

  Figure.prototype.drawAll = function () {
    this.views.forEach(function (view) { if (view.geometry) renderView(view, false); });
  };

  Figure.prototype.requestDraw = function () {
    if (this.pending) return;
    this.pending = true;
    var self = this;
    window.requestAnimationFrame(function () {
      self.pending = false;
      self.drawAll();
    });
  };

  Figure.prototype.attachControls = function (canvas) {
    var figure = this, camera = this.camera;
    var drag = null;
    canvas.style.touchAction = "none";
    canvas.style.cursor = "grab";
    canvas.addEventListener("pointerdown", function (event) {
      drag = { x: event.clientX, y: event.clientY, id: event.pointerId };
      if (canvas.setPointerCapture) {
        try { canvas.setPointerCapture(event.pointerId); } catch (err) { /* not capturable */ }
      }
      canvas.style.cursor = "grabbing";
      event.preventDefault();
    });
    canvas.addEventListener("pointermove", function (event) {
      if (!drag || event.pointerId !== drag.id) return;
      var dx = event.clientX - drag.x, dy = event.clientY - drag.y;
      drag.x = event.clientX;
      drag.y = event.clientY;
      camera.yaw += dx * 0.01;
      camera.pitch = Math.max(-MAX_PITCH, Math.min(MAX_PITCH, camera.pitch + dy * 0.01));
      figure.requestDraw();
    });
    function endDrag(event) {
      if (!drag || event.pointerId !== drag.id) return;
      drag = null;
      canvas.style.cursor = "grab";
    }
    canvas.addEventListener("pointerup", endDrag);
    canvas.addEventListener("pointercancel", endDrag);
    canvas.addEventListener("wheel", function (event) {
      event.preventDefault();
      var step = event.deltaMode === 1 ? event.deltaY * 16 : event.deltaY;
      var limit = figure.frame.radius;
      camera.distance = Math.max(limit * 0.3, Math.min(limit * 40, camera.distance * Math.exp(step * 0.0015)));
      figure.requestDraw();
    }, { passive: false });
    canvas.addEventListener("dblclick", function (event) {
      event.preventDefault();
      figure.resetCamera();
      figure.requestDraw();
    });
  };

  function setUpView(figure, holder) {
    var canvas = holder.querySelector("canvas.mv-canvas");
    if (!canvas) return null;
    var payload = readJson(holder.querySelector("script.mv-mesh")) || { empty: true };
    var view = { figure: figure, canvas: canvas, geometry: null, empty: false, drawn: 0,
                 poster: holder.querySelector("img.mv-poster") };
    if (payload.empty || !payload.faceCount) {
      view.empty = true;
      placeholder(canvas, "no surface");
      return view;
    }
    var size = Number(canvas.getAttribute("data-size")) || 220;
    var ratio = Math.min(window.devicePixelRatio || 1, 2);
    canvas.width = Math.round(size * ratio);
    canvas.height = Math.round(size * ratio);
    canvas.style.width = size + "px";
    canvas.style.height = size + "px";
    view.context2d = canvas.getContext("2d");
    view.geometry = flatGeometry(payload);
    return view;
  }

  function publish(drawn, total, empty) {
    var root = document.documentElement.dataset;
    root.viewersDrawn = String(drawn);
    root.viewersTotal = String(total);
    root.viewersEmpty = String(empty);
  }

  function start() {
    if (started) return;
    started = true;
    var figures = [];
    var elements = document.querySelectorAll("[data-mv-figure]");
    for (var i = 0; i < elements.length; i++) {
      var figure = new Figure(elements[i]);
      var holders = elements[i].querySelectorAll(".mv-view");
      for (var j = 0; j < holders.length; j++) {
        var view = setUpView(figure, holders[j]);
        if (!view) continue;
        figure.views.push(view);
        pageViews.push(view);
      }
      figures.push(figure);
    }
    var withMesh = pageViews.filter(function (view) { return view.geometry; });
    var emptyCount = pageViews.length - withMesh.length;
    if (withMesh.length && !getRenderer()) {
      console.warn("mesh viewer: WebGL is not available, 3D views are not shown");
      document.documentElement.dataset.viewersError = "no webgl";
      withMesh.forEach(function (view) {
        if (view.poster) {  // the static picture stays; the empty canvas goes
          view.poster.title = "static picture: the 3D view needs WebGL, which this browser does not offer";
          view.canvas.parentNode.removeChild(view.canvas);
        } else {
          placeholder(view.canvas, "3D view needs WebGL, which this browser does not offer");
        }
      });
      publish(0, pageViews.length, emptyCount);
      return;
    }
    var drawn = 0;
    withMesh.forEach(function (view) {
      if (view.poster) {  // WebGL works: the live view replaces the static picture
        view.poster.parentNode.removeChild(view.poster);
        view.poster = null;
        view.canvas.style.display = "block";
      }
      var count = renderView(view, true);
      view.drawn = Math.max(count, 0);
      view.canvas.dataset.drawnPixels = String(view.drawn);
      if (view.drawn > 0) drawn++;
    });
    figures.forEach(function (figure) {
      figure.views.forEach(function (view) {
        if (view.geometry) figure.attachControls(view.canvas);
      });
    });
    publish(drawn, pageViews.length, emptyCount);
  }

  if (document.readyState === "loading") {
    document.addEventListener("DOMContentLoaded", start);
  } else {
    start();
  }
})();
