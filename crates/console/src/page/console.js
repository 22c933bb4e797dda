// sightline console page: our own script (no library), embedded in the binary.
// State for tests and curious users: window.sightline.
"use strict";
(() => {
  const $ = (id) => document.getElementById(id);
  const MAX_POINTS = 600; // samples kept for the plots
  const S = (window.sightline = {
    samples: 0, // sample events received
    gaps: 0, // samples the stream reported missed
    last: null, // the latest sample
    config: null, // /api/state's "console"
    t: [], err: [], u: [], // plot series
    drawn: 0, // plot redraws
    lastRange: null,
    messages: [],
  });

  const fmt = (x, d = 3) => (x === null || x === undefined ? "–" : Number(x).toFixed(d));
  const vec = (v, d = 3) => (v ? "(" + v.map((x) => fmt(x, d)).join(", ") + ")" : "–");
  const ms = (x) => (x === null || x === undefined ? "–" : fmt(x, 1) + " ms");

  function message(text, bad) {
    const m = $("msg");
    m.textContent = text;
    m.className = bad ? "bad" : "ok";
    S.messages.push({ text, bad: !!bad });
  }

  async function post(path, body) {
    const opts = { method: "POST", headers: {} };
    if (body !== undefined) {
      opts.headers["Content-Type"] = "application/json";
      opts.body = JSON.stringify(body);
    }
    const r = await fetch(path, opts);
    const j = await r.json().catch(() => ({ error: "HTTP " + r.status }));
    if (!r.ok) throw new Error(j.error || "HTTP " + r.status);
    return j;
  }

  // ---- setup from /api/state -------------------------------------------------------------
  async function loadConfig() {
    const r = await fetch("/api/state");
    const j = await r.json();
    const c = (S.config = j.console);
    $("title").textContent = c.title + " · T = " + c.sample_time_s + " s · " + c.listen;
    if (!c.loopback) {
      const w = $("exposed");
      w.hidden = false;
      w.textContent =
        "This console listens on " + c.listen + ", not only on loopback: anyone who can reach " +
        "that address can watch, retune and halt this head.";
    }
    const sel = $("controller");
    sel.textContent = "";
    for (const ctl of c.controllers) {
      const o = document.createElement("option");
      o.value = ctl.name;
      o.textContent = ctl.name + " — " + ctl.law;
      sel.appendChild(o);
    }
    $("range").textContent = c.range;
    if (j.sample) onSample(j.sample);
  }

  // Console counters and the range in use (another page may have changed it), every 2 s.
  async function refreshConsole() {
    try {
      const j = await (await fetch("/api/state")).json();
      const c = j.console, st = c.stats;
      S.config = c;
      $("range").textContent = c.range;
      $("n-console").textContent =
        st.connections + " connections · images sent " + st.frames_sent + ", dropped " +
        st.frames_dropped + " · samples " + st.samples + (st.samples_lost ? ", lost " + st.samples_lost : "");
    } catch (e) {
      $("n-console").textContent = "cannot read /api/state";
    }
  }

  // ---- the live samples -------------------------------------------------------------------
  function controllerInfo(name) {
    return S.config ? S.config.controllers.find((c) => c.name === name) : undefined;
  }

  function status(s) {
    const st = $("status");
    if (s.halted) {
      st.textContent = "HALTED";
      st.className = "chip bad";
    } else if (s.lost) {
      st.textContent = "target lost: " + s.target + " (" + s.lost_frames + ")";
      st.className = "chip warn";
    } else {
      st.textContent = "tracking";
      st.className = "chip ok";
    }
  }

  function onSample(s) {
    if (S.last && s.seq <= S.last.seq) return; // already shown (state, then the stream)
    S.samples += 1;
    S.last = s;
    S.t.push(s.t_s);
    S.err.push(s.error_deg);
    S.u.push(s.u_rad_s);
    if (S.t.length > MAX_POINTS) {
      S.t.shift();
      S.err.shift();
      S.u.shift();
    }
    status(s);
    $("n-k").textContent = s.k + ", " + fmt(s.t_s, 2) + " s";
    $("n-theta").textContent = vec(s.theta_rad, 4);
    $("n-u").textContent = vec(s.u_rad_s, 4);
    $("n-a").textContent = vec(s.a, 4);
    $("n-ad").textContent = vec(s.a_d, 4);
    $("n-err").textContent = fmt(s.error_deg, 3) + "°";
    $("n-target").textContent = s.target + (s.lost ? " · lost " + s.lost_frames + " samples" : "");
    const info = controllerInfo(s.controller);
    $("n-ctrl").textContent =
      s.controller + " · " + (info ? info.gain_name : "gain") + " = " + fmt(s.gain, 4);
    $("n-s").textContent = vec(s.s, 5);
    $("n-z").textContent = vec(s.z, 5);
    const d = s.deadlines;
    $("n-dead").textContent =
      "missed " + d.missed + " · lateness " + ms(d.lateness_ms) + " (max " + ms(d.max_lateness_ms) +
      ") · work " + ms(d.work_ms) + " (max " + ms(d.max_work_ms) + ")";
    $("n-drops").textContent = String(s.frame_drops);
    const lat = $("n-lat");
    lat.textContent = ms(s.latency_ms) + " / " + ms(s.delay_margin_ms);
    lat.className = s.latency_within_margin === false ? "over" : s.latency_within_margin ? "under" : "";
    const gainName = info ? info.gain_name : "gain";
    $("gain-name").textContent = gainName;
    if (s.gain_bound) {
      $("bound").textContent =
        "stable for " + fmt(s.gain_bound[0], 4) + " < " + gainName + " < " + fmt(s.gain_bound[1], 4) +
        (s.gain_bound_exact ? " (Theorem 1)" : " (nominal loop, numerical)");
    } else {
      $("bound").textContent = "no stable gain known";
    }
    const gi = $("gain");
    if (document.activeElement !== gi && gi.dataset.controller !== s.controller) {
      gi.value = s.gain;
      gi.dataset.controller = s.controller;
      $("controller").value = s.controller;
    }
    requestDraw();
  }

  // ---- plots (canvas) ---------------------------------------------------------------------
  let drawPending = false;
  function requestDraw() {
    if (!drawPending) {
      drawPending = true;
      requestAnimationFrame(() => {
        drawPending = false;
        draw();
      });
    }
  }

  const COLORS = ["#4fc3f7", "#ffb74d", "#ba68c8", "#81c784", "#e57373", "#fff176", "#90a4ae", "#f06292"];

  function plot(canvas, t, series, symmetric) {
    const ctx = canvas.getContext("2d");
    const W = canvas.width, H = canvas.height, L = 48, R = 8, T = 8, B = 20;
    ctx.fillStyle = "#111418";
    ctx.fillRect(0, 0, W, H);
    if (t.length < 1) return;
    const t0 = t[0], t1 = Math.max(t[t.length - 1], t0 + 1e-9);
    let lo = Infinity, hi = -Infinity;
    for (const s of series) for (const v of s) if (v !== null && isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    if (!isFinite(lo)) { lo = 0; hi = 1; }
    if (symmetric) { const m = Math.max(Math.abs(lo), Math.abs(hi), 1e-6); lo = -m; hi = m; }
    else { lo = Math.min(0, lo); hi = Math.max(hi, lo + 1e-6); }
    const pad = (hi - lo) * 0.08; lo -= symmetric ? pad : 0; hi += pad;
    const X = (x) => L + ((x - t0) / (t1 - t0)) * (W - L - R);
    const Y = (y) => T + (1 - (y - lo) / (hi - lo)) * (H - T - B);
    ctx.strokeStyle = "#2a2f36"; ctx.fillStyle = "#9aa3ad"; ctx.font = "11px sans-serif"; ctx.lineWidth = 1;
    for (let i = 0; i <= 4; i++) {
      const y = lo + ((hi - lo) * i) / 4;
      ctx.beginPath(); ctx.moveTo(L, Y(y)); ctx.lineTo(W - R, Y(y)); ctx.stroke();
      ctx.fillText(y.toPrecision(3), 2, Y(y) + 4);
    }
    ctx.fillText(t0.toFixed(1) + " s", L, H - 5);
    ctx.fillText(t1.toFixed(1) + " s", W - R - 40, H - 5);
    series.forEach((s, j) => {
      ctx.strokeStyle = COLORS[j % COLORS.length]; ctx.lineWidth = 1.6; ctx.beginPath();
      let pen = false;
      for (let i = 0; i < s.length; i++) {
        const v = s[i];
        if (v === null || !isFinite(v)) { pen = false; continue; }
        if (pen) ctx.lineTo(X(t[i]), Y(v)); else ctx.moveTo(X(t[i]), Y(v));
        pen = true;
      }
      ctx.stroke();
    });
  }

  function draw() {
    S.drawn += 1;
    plot($("plot-error"), S.t, [S.err], false);
    const n = S.u.reduce((m, u) => Math.max(m, u ? u.length : 0), 0);
    const rates = [];
    for (let j = 0; j < n; j++) rates.push(S.u.map((u) => (u && j < u.length ? u[j] : null)));
    plot($("plot-rates"), S.t, rates, true);
  }

  // ---- the event stream -------------------------------------------------------------------
  function connect() {
    const es = new EventSource("/api/stream");
    es.onopen = () => { $("link").textContent = "live"; $("link").className = "chip ok"; };
    es.onmessage = (e) => onSample(JSON.parse(e.data));
    es.addEventListener("gap", (e) => { S.gaps += JSON.parse(e.data).missed; });
    es.onerror = () => { $("link").textContent = "reconnecting…"; $("link").className = "chip warn"; };
  }

  // ---- images -----------------------------------------------------------------------------
  function startImage(side) {
    const img = $(side);
    img.onerror = () => setTimeout(() => { img.src = "/" + side + ".mjpg?r=" + Date.now(); }, 1000);
    img.src = "/" + side + ".mjpg";
    img.addEventListener("click", async (ev) => {
      if (!img.naturalWidth) return;
      const r = img.getBoundingClientRect();
      // Pixel centres at integer coordinates (OpenCV): the left edge of the image is x = -0.5.
      const x = ((ev.clientX - r.left) * img.naturalWidth) / r.width - 0.5;
      const y = ((ev.clientY - r.top) * img.naturalHeight) / r.height - 0.5;
      try {
        const j = await post("/api/range", { side, x, y });
        S.lastRange = j.range;
        $("range").textContent = j.range;
        message("learned " + j.range + " from the " + side + " image at (" + x.toFixed(1) + ", " + y.toFixed(1) + ")");
      } catch (e) {
        message(e.message, true);
      }
    });
  }

  // ---- controls ---------------------------------------------------------------------------
  function wire() {
    $("halt").onclick = async () => {
      try { await post("/api/halt"); message("halt sent"); } catch (e) { message(e.message, true); }
    };
    $("resume").onclick = async () => {
      try { await post("/api/resume"); message("resume sent"); } catch (e) { message(e.message, true); }
    };
    $("switch").onclick = async () => {
      const name = $("controller").value;
      try { await post("/api/controller", { name }); message("switching to " + name); } catch (e) { message(e.message, true); }
    };
    $("set-gain").onclick = async () => {
      const text = $("gain").value.trim();
      const g = Number(text);
      const s = S.last;
      if (text === "" || !isFinite(g)) { message("the gain must be a number, got \"" + text + "\"", true); return; }
      if (s && s.gain_bound && !(g > s.gain_bound[0] && g < s.gain_bound[1])) {
        message("refused: " + g + " is outside the stable set (" + fmt(s.gain_bound[0], 4) + ", " + fmt(s.gain_bound[1], 4) + ")", true);
        return;
      }
      try {
        const j = await post("/api/gain", { gain: g });
        message("gain " + j.gain + " sent to " + j.controller + " (delay margin " + ms(j.delay_margin_ms) + ")");
      } catch (e) { message(e.message, true); }
    };
    $("set-range").onclick = async () => {
      const text = $("range-text").value.trim();
      try {
        const j = await post("/api/range", { range: text });
        S.lastRange = j.range; $("range").textContent = j.range; message("range " + j.range + " sent");
      } catch (e) { message(e.message, true); }
    };
  }

  wire();
  startImage("left");
  startImage("right");
  loadConfig().catch((e) => message("cannot read /api/state: " + e.message, true)).finally(connect);
  setInterval(refreshConsole, 2000);
})();
