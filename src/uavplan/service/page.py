"""The operator's page served at ``GET /``: one self-contained HTML document (no script,
style or font from the network) that polls the API once a second with a bearer token.

The token is typed into the page (kept in the tab's ``sessionStorage``) or given in the
address's fragment, ``/#token=...``, which never reaches the server's logs. The page shows
the mission state, battery and progress, a map of the current sortie (depot, stops in flight
order, the vehicle) and the waiting requests, and every request by application with its
status; an operator's token also gets the dispatch button.
"""

from __future__ import annotations

PAGE_HTML = """<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>uavplan service</title>
<style>
body { font: 14px/1.4 system-ui, sans-serif; margin: 0; color: #222; background: #fafafa; }
header { display: flex; gap: 1.5em; align-items: center; padding: .6em 1em;
         background: #1f3a5f; color: #fff; flex-wrap: wrap; }
header b { font-weight: 600; }
main { display: grid; grid-template-columns: minmax(320px, 1fr) minmax(360px, 1.3fr);
       gap: 1em; padding: 1em; }
section { background: #fff; border: 1px solid #ddd; border-radius: 6px; padding: .6em; }
h2 { font-size: 1em; margin: 0 0 .4em; }
table { border-collapse: collapse; width: 100%; font-size: 13px; }
th, td { text-align: left; padding: 2px 6px; border-bottom: 1px solid #eee; }
.st-queued { color: #666; } .st-planned { color: #1f5fbf; } .st-in_flight { color: #b26b00; }
.st-delivered { color: #197a2b; } .st-deferred { color: #8a5a00; }
.st-cancelled, .st-failed { color: #a11; }
#map { width: 100%; height: 420px; background: #eef3f7; border-radius: 4px; }
#err { color: #ffb3b3; }
button { font: inherit; padding: .2em .8em; }
input { font: inherit; width: 22em; }
</style>
</head>
<body>
<header>
  <span><b>uavplan</b> service</span>
  <span>mission: <b id="mission">-</b></span>
  <span>sortie: <b id="sortie">-</b></span>
  <span>battery: <b id="battery">-</b></span>
  <span>progress: <b id="progress">-</b></span>
  <span>planning: <b id="latency">-</b></span>
  <span>queue: <b id="queue">-</b></span>
  <button id="dispatch" hidden>Dispatch</button>
  <span id="err"></span>
</header>
<main>
  <section>
    <h2>Sortie and queue</h2>
    <svg id="map" viewBox="0 0 600 420" role="img" aria-label="map of the sortie"></svg>
    <p id="plan-note"></p>
  </section>
  <section>
    <h2>Requests</h2>
    <form id="login"><label>Token <input id="token" type="password" autocomplete="off"></label>
      <button type="submit">Use</button></form>
    <div id="apps"></div>
  </section>
</main>
<script>
"use strict";
const $ = (id) => document.getElementById(id);
let token = "";
const fromHash = new URLSearchParams(location.hash.slice(1)).get("token");
if (fromHash) { token = fromHash; sessionStorage.setItem("uavplan-token", token);
  history.replaceState(null, "", location.pathname); }
else { token = sessionStorage.getItem("uavplan-token") || ""; }
$("login").addEventListener("submit", (e) => { e.preventDefault();
  token = $("token").value.trim(); sessionStorage.setItem("uavplan-token", token); tick(); });
$("dispatch").addEventListener("click", async () => {
  const r = await fetch("/v1/dispatch", {method: "POST", headers: auth()});
  const body = await r.json();
  $("err").textContent = r.ok ? "" : (body.error || r.statusText);
  tick();
});
function auth() { return {"Authorization": "Bearer " + token}; }
async function get(path) {
  const r = await fetch(path, {headers: auth()});
  if (!r.ok) { throw new Error(path + ": " + r.status); }
  return r.json();
}
function text(el, s) { el.textContent = s == null ? "-" : String(s); }
function clock(iso) { return iso ? iso.slice(11, 19) : ""; }
function el(tag, attrs, children) {
  const ns = ["svg", "circle", "polyline", "text", "rect", "path", "g"].includes(tag)
    ? "http://www.w3.org/2000/svg" : null;
  const e = ns ? document.createElementNS(ns, tag) : document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) { e.setAttribute(k, v); }
  for (const c of children || []) { e.append(c); }
  return e;
}
function drawMap(plan, requests, status) {
  const svg = $("map");
  svg.replaceChildren();
  const pts = [[plan.depot.lat, plan.depot.lon]];
  for (const s of plan.stops) { pts.push([s.lat, s.lon]); }
  const waiting = requests.filter((r) => ["queued", "deferred"].includes(r.status));
  for (const r of waiting) { pts.push([r.lat, r.lon]); }
  const v = status.vehicle;
  if (v.lat != null) { pts.push([v.lat, v.lon]); }
  let [la0, la1, lo0, lo1] = [90, -90, 180, -180];
  for (const [la, lo] of pts) { la0 = Math.min(la0, la); la1 = Math.max(la1, la);
    lo0 = Math.min(lo0, lo); lo1 = Math.max(lo1, lo); }
  const k = Math.cos(((la0 + la1) / 2) * Math.PI / 180);
  const w = Math.max((lo1 - lo0) * k, 1e-4), h = Math.max(la1 - la0, 1e-4);
  const s = Math.min(560 / w, 380 / h);
  const xy = (la, lo) => [20 + (lo - lo0) * k * s, 400 - (la - la0) * s];
  const route = [xy(plan.depot.lat, plan.depot.lon)];
  for (const st of plan.stops) { route.push(xy(st.lat, st.lon)); }
  route.push(route[0]);
  if (plan.stops.length) {
    svg.append(el("polyline", {points: route.map((p) => p.join(",")).join(" "),
      fill: "none", stroke: "#1f5fbf", "stroke-width": 2, class: "route"}));
  }
  for (const r of waiting) {
    const [x, y] = xy(r.lat, r.lon);
    svg.append(el("circle", {cx: x, cy: y, r: 5, fill: "#bbb", class: "waiting"},
      [el("title", {}, [r.app + ": " + r.status])]));
  }
  plan.stops.forEach((st, i) => {
    const [x, y] = xy(st.lat, st.lon);
    svg.append(el("circle", {cx: x, cy: y, r: 8, class: "stop",
      fill: st.done ? "#197a2b" : "#1f5fbf"}, [el("title", {}, [st.app + " " + st.id])]));
    svg.append(el("text", {x: x + 10, y: y + 4, "font-size": 12}, [String(i + 1)]));
  });
  const [dx, dy] = xy(plan.depot.lat, plan.depot.lon);
  svg.append(el("rect", {x: dx - 7, y: dy - 7, width: 14, height: 14, fill: "#222",
    class: "depot"}));
  if (v.lat != null) {
    const [x, y] = xy(v.lat, v.lon);
    svg.append(el("path", {d: `M${x},${y - 10} L${x + 7},${y + 7} L${x - 7},${y + 7} Z`,
      fill: "#e0521b", class: "vehicle"}));
  }
}
function drawRequests(requests) {
  const byApp = new Map();
  for (const r of requests) {
    if (!byApp.has(r.app)) { byApp.set(r.app, []); }
    byApp.get(r.app).push(r);
  }
  const out = [];
  for (const [app, rows] of byApp) {
    const head = el("tr", {}, ["ref", "status", "predicted", "delivered", "met", "reason"]
      .map((h) => el("th", {}, [h])));
    const body = rows.map((r) => el("tr", {class: "request", "data-id": r.id}, [
      el("td", {}, [r.ref || r.id]),
      el("td", {class: "st-" + r.status}, [r.status]),
      el("td", {}, [clock(r.predicted_arrival)]),
      el("td", {}, [clock(r.delivered_at)]),
      el("td", {}, [r.met == null ? "" : (r.met ? "yes" : "no")]),
      el("td", {}, [r.reason || ""]),
    ]));
    out.push(el("h2", {}, [app]), el("table", {class: "app"}, [head, ...body]));
  }
  $("apps").replaceChildren(...out);
}
async function tick() {
  if (!token) { $("err").textContent = "enter a token"; return; }
  try {
    const [status, plan, reqs] = await Promise.all(
      [get("/v1/status"), get("/v1/plan"), get("/v1/requests")]);
    const v = status.vehicle;
    text($("mission"), status.mission);
    text($("sortie"), status.sortie);
    text($("battery"), v.charge == null ? null : Math.round(v.charge * 100) + " %");
    const done = plan.stops.filter((s) => s.done).length;
    text($("progress"), plan.stops.length ? done + " / " + plan.stops.length : null);
    text($("latency"), status.last_planning_latency_ms == null ? null
      : Math.round(status.last_planning_latency_ms) + " ms");
    text($("queue"), status.queue_length);
    $("plan-note").textContent = plan.status === "none" ? "no sortie planned"
      : "sortie " + plan.sortie + " (" + plan.status + "), departure " + clock(plan.departure);
    drawMap(plan, reqs.requests, status);
    drawRequests(reqs.requests);
    $("login").hidden = true;
    $("dispatch").hidden = !status.you.operator;
    $("err").textContent = "";
  } catch (e) {
    $("err").textContent = String(e.message || e);
    $("login").hidden = false;
  }
}
tick();
setInterval(tick, 1000);
</script>
</body>
</html>
"""
