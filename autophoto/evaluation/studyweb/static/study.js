// The study's pages: the consent form (consent.html) and the study itself (study.html).
// Every answer is POSTed and the next pair shown only from the server's reply, which it sends
// after the answer is committed: what the page shows as answered is saved.
"use strict";

function $(id) { return document.getElementById(id); }

async function call(method, url, body) {
  const opts = { method, headers: {} };
  if (body !== undefined) {
    opts.headers["Content-Type"] = "application/json";
    opts.body = JSON.stringify(body);
  }
  const r = await fetch(url, opts);
  let data = {};
  try { data = await r.json(); } catch (e) { data = {}; }
  return { status: r.status, data };
}

function consentPage() {
  const agree = $("agree"), start = $("start");
  call("GET", "/api/info").then(({ status, data }) => {
    if (status === 200) $("n-items").textContent = String(data.items);
  });
  agree.addEventListener("change", () => { start.disabled = !agree.checked; });
  $("consent-form").addEventListener("submit", async (ev) => {
    ev.preventDefault();
    if (!agree.checked) return;
    start.disabled = true;
    const { status, data } = await call("POST", "/api/start", { consent: true });
    if (status === 201) { window.location.assign(data.url); return; }
    $("error").textContent = data.error || `the server answered ${status}; please reload the page`;
    start.disabled = false;
  });
}

function studyPage() {
  const token = window.location.pathname.split("/")[2];
  const api = `/api/s/${token}`;
  const buttons = ["answer-left", "answer-tie", "answer-right"].map($);
  let state = null, shownAt = null, busy = false;
  $("resume-link").textContent = window.location.href;
  $("resume-link").href = window.location.href;

  function enable(on) { buttons.forEach((b) => { b.disabled = !on; }); }

  function show(s) {
    state = s;
    $("progress").max = s.total;
    $("progress").value = s.position;
    $("progress-text").textContent = `${s.position} / ${s.total}`;
    if (s.done) {
      $("pair").hidden = true;
      $("done").hidden = false;
      $("code").textContent = s.code || "";
      document.body.dataset.state = "done";
      return;
    }
    enable(false);
    shownAt = null;
    document.body.dataset.state = "loading";
    const left = $("left"), right = $("right");
    left.src = s.item.left;
    right.src = s.item.right;
    $("pair").hidden = false;
    // the clock starts once both photos are decoded and on screen (decode() also settles when
    // the same photo is shown twice, or again)
    const shown = s;
    Promise.all([left.decode(), right.decode()]).then(() => {
      if (state !== shown) return;
      shownAt = performance.now();
      enable(true);
      document.body.dataset.state = "ready";
      document.body.dataset.position = String(s.position);
    }, () => { $("error").textContent = "a photo did not load; please reload the page"; });
  }

  async function load() {
    const { status, data } = await call("GET", `${api}/next`);
    if (status === 200) show(data);
    else $("error").textContent = data.error || `the server answered ${status}`;
  }

  async function answer(choice) {
    if (busy || !state || state.done || shownAt === null) return;
    busy = true;
    enable(false);
    const body = { position: state.position, item: state.item.id, answer: choice,
                   response_ms: Math.round(performance.now() - shownAt) };
    try {
      const { status, data } = await call("POST", `${api}/answer`, body);
      if (status === 200) { $("error").textContent = ""; show(data); }
      else if (status === 409) await load();  // answered elsewhere (another tab): go on from the server's state
      else { $("error").textContent = data.error || `the server answered ${status}`; enable(true); }
    } catch (e) {
      $("error").textContent = "the study server could not be reached; your answers so far are saved, try again";
      enable(true);
    } finally {
      busy = false;
    }
  }

  buttons.forEach((b) => b.addEventListener("click", () => answer(b.dataset.answer)));
  document.addEventListener("keydown", (ev) => {
    if (ev.repeat || ev.altKey || ev.ctrlKey || ev.metaKey) return;
    const choice = { ArrowLeft: "left", ArrowRight: "right", ArrowDown: "tie", s: "tie", S: "tie" }[ev.key];
    if (choice) { ev.preventDefault(); answer(choice); }
  });
  load();
}

document.addEventListener("DOMContentLoaded", () => {
  if ($("consent-page")) consentPage();
  if ($("study-page")) studyPage();
});
