// cdp serve's page: plain JS over the JSON API (docs/live.md). No framework, no CDN.
"use strict";

const $ = (id) => document.getElementById(id);
let info = null;
let sess = JSON.parse(sessionStorage.getItem("cdp-session") || "null");
let state = null;
let busy = false;

function el(tag, attrs, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

async function api(method, path, body) {
  const headers = { "Content-Type": "application/json" };
  if (sess) headers["Authorization"] = "Bearer " + sess.token;
  const r = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  const data = await r.json();
  if (!r.ok) throw new Error(data.error || r.statusText);
  return data;
}

function say(text, bad) {
  $("status").textContent = text;
  $("status").className = bad ? "bad" : "";
}

function show(section) {
  for (const s of ["start", "game", "finished"]) $(s).hidden = s !== section && !(s === "game" && section === "finished");
}

async function boot() {
  document.body.dataset.busy = "0";
  info = await api("GET", "/api/info");
  $("title").textContent = "cdp serve: " + info.domain;
  if (info.study) {
    $("consent").hidden = false;
    $("consent-text").textContent = info.study.consent;
    $("start-btn").textContent = "I agree, start";
  } else {
    $("demo-options").hidden = false;
    $("participant").value = "demo";
    for (const m of info.methods) $("method").append(el("option", { value: m }, m));
    $("method").value = info.method;
    for (const g of info.goals) $("goal").append(el("option", { value: g }, g));
  }
  if (sess) {
    try { render(await api("GET", "/api/sessions/" + sess.id)); return; }
    catch (e) { sess = null; sessionStorage.removeItem("cdp-session"); }
  }
  show("start");
}

async function start(ev) {
  ev.preventDefault();
  const body = { participant: $("participant").value.trim() };
  if (!info.study) {
    body.method = $("method").value;
    body.goal = $("goal").value || null;
    body.seed = parseInt($("seed").value || "0", 10);
  }
  try {
    sess = null;
    const r = await api("POST", "/api/sessions", body);
    sess = { id: r.id, token: r.token, participant: body.participant };
    sessionStorage.setItem("cdp-session", JSON.stringify(sess));
    say("");
    render(r.state);
  } catch (e) { say(e.message, true); }
}

async function play(body) {
  if (busy || !state || state.finished) return;
  busy = true;
  document.body.dataset.busy = "1";  // tests and screen readers can wait on it
  $("choices").hidden = true;  // an old question is never answered by a new line
  try {
    const r = await api("POST", "/api/sessions/" + sess.id + "/human", body);
    $("choices").hidden = true;
    if (r.parsed === null) {
      say("I am not sure what you did: please pick one.");
      const box = $("choice-buttons");
      box.replaceChildren();
      for (const c of r.candidates) {
        const b = el("button", { type: "button", class: "choice-btn", "data-step": c.step },
          c.step + "  (" + Math.round(100 * c.score) + " %)");
        b.onclick = () => play({ step: c.step });
        box.append(b);
      }
      $("choices").hidden = false;
    } else {
      say("You: " + r.parsed);
      $("say-input").value = "";
    }
    render(r.state);
  } catch (e) { say(e.message, true); }
  finally { busy = false; document.body.dataset.busy = "0"; }
}

function render(s) {
  state = s;
  show(s.finished ? "finished" : "game");
  $("goal-line").hidden = !s.goal;
  $("goal-name").textContent = s.goal || "";
  const r = s.robot_last;
  $("robot-step").textContent = r ? (r.step || "(waits)") : "waiting for you";
  $("robot-why").textContent = r ? r.why : "";
  if (s.internals) {
    $("internals").hidden = false;
    $("internals-text").textContent = JSON.stringify(s.internals, null, 1);
  }
  const kitchen = s.view.kind === "collab";
  document.querySelector("#robot .who").textContent = kitchen ? "Robot:" : "Seeker:";
  $("say-input").placeholder = kitchen ? "e.g. I'll get the oats" : "e.g. go north";
  $("view").hidden = !kitchen;
  $("hider").hidden = kitchen;
  if (kitchen) drawKitchen(s.view); else drawGrid(s.view);
  const steps = $("steps");
  steps.replaceChildren();
  for (const st of s.legal) {
    const b = el("button", { type: "button", class: "step-btn", "data-step": st }, st);
    b.onclick = () => play({ step: st });
    steps.append(b);
  }
  const done = $("done");
  done.replaceChildren();
  for (const [agent, step] of s.done) done.append(el("li", { class: agent === s.agent ? "you" : "them" }, (agent === s.agent ? "you: " : agent + ": ") + step));
  $("say-form").hidden = s.finished;
  if (s.finished) finish(s);
}

function drawKitchen(v) {
  const box = $("view");
  box.replaceChildren();
  for (const p of v.places) {
    const d = el("div", { class: "place", "data-predicate": p.predicate });
    d.append(el("h4", {}, p.label));
    for (const it of p.items) d.append(el("span", { class: "chip" }, it.replaceAll("_", " ")));
    box.append(d);
  }
  for (const c of v.containers) {
    const d = el("div", { class: "place container", "data-container": c.name });
    d.append(el("h4", {}, c.name.replaceAll("_", " ")));
    for (const [pred, it] of c.items) d.append(el("span", { class: "chip", title: pred }, it.replaceAll("_", " ")));
    box.append(d);
  }
}

function drawGrid(v) {
  // the hider's first-person view: the cells it sees now are lit, the rest is dark;
  // the seeker is drawn only when the hider sees it
  const g = $("grid");
  g.replaceChildren();
  g.style.gridTemplateColumns = "repeat(" + v.cols + ", 1.6em)";
  const seen = new Set(v.visible.map(([r, c]) => r + "," + c));
  for (let r = 0; r < v.rows; r++) for (let c = 0; c < v.cols; c++) {
    const cell = el("div", { class: "cell " + (seen.has(r + "," + c) ? "seen" : "unseen"), "data-cell": r + "," + c });
    if (v.hider.row === r && v.hider.col === c) { cell.textContent = arrow(v.hider.heading); cell.classList.add("me"); }
    if (v.seeker && v.seeker.row === r && v.seeker.col === c) { cell.textContent = "S"; cell.classList.add("seeker"); }
    g.append(cell);
  }
  $("hider-status").textContent = "time " + v.t + " of " + v.max_steps + (v.seeker ? ": the seeker is in sight!" : "") + (v.caught ? " You were caught." : "");
}

const ARROWS = { N: "\u2191", NE: "\u2197", E: "\u2192", SE: "\u2198", S: "\u2193", SW: "\u2199", W: "\u2190", NW: "\u2196" };
function arrow(h) { return ARROWS[h] || "\u25cf"; }

// arrow keys move N/S/W/E; Home, PageUp, End, PageDown the diagonals; space stays
const KEYS = { ArrowUp: "N", ArrowDown: "S", ArrowLeft: "W", ArrowRight: "E", Home: "NW", PageUp: "NE", End: "SW", PageDown: "SE", " ": "stay", ".": "stay" };

document.addEventListener("keydown", (ev) => {
  if (!state || state.view.kind === "collab" || ev.target === $("say-input")) return;
  const st = KEYS[ev.key];
  if (st && state.legal.includes(st)) { ev.preventDefault(); play({ step: st }); }
});

function finish(s) {
  $("say-form").hidden = true;
  const items = info.study ? info.study.items : [];
  $("q-form").hidden = !(s.questionnaire && items.length);
  if (!$("q-form").hidden && !$("q-items").children.length) {
    for (const it of items) {
      const f = el("fieldset", { class: "likert" });
      f.append(el("legend", {}, it.text));
      for (let k = 1; k <= info.study.scale; k++) {
        const lab = el("label", {});
        lab.append(el("input", { type: "radio", name: it.id, value: String(k), required: "" }), " " + k);
        f.append(lab);
      }
      $("q-items").append(f);
    }
  }
}

async function answer(ev) {
  ev.preventDefault();
  const answers = {};
  for (const it of info.study.items) answers[it.id] = parseInt(document.querySelector("input[name='" + it.id + "']:checked").value, 10);
  try {
    await api("POST", "/api/sessions/" + sess.id + "/answers", { answers });
    $("q-form").hidden = true;
    $("q-thanks").hidden = false;
  } catch (e) { say(e.message, true); }
}

function next() {
  const who = sess ? sess.participant : "";
  sess = null; state = null;
  sessionStorage.removeItem("cdp-session");
  $("q-items").replaceChildren(); $("q-thanks").hidden = true;
  $("participant").value = who || $("participant").value;
  show("start");
}

$("start-form").addEventListener("submit", start);
$("say-form").addEventListener("submit", (ev) => { ev.preventDefault(); const t = $("say-input").value.trim(); if (t) play({ text: t }); });
$("q-form").addEventListener("submit", answer);
$("next-btn").addEventListener("click", next);
boot().catch((e) => say(e.message, true));
