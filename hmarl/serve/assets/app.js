// The participant's page of `hmarl serve`: the consent button, the game, the questionnaire, the end.
// Everything shown comes from the server's view (/api/s/TOKEN/view) and is set as text, never as markup.
"use strict";

const meta = (name) => document.querySelector(`meta[name="${name}"]`).content;
const csrf = meta("hmarl-csrf");
const token = meta("hmarl-token");
const speechOffered = meta("hmarl-speech") === "on" && "speechSynthesis" in window;
const main = document.getElementById("main");
let announcer = null;
let lastAnnounced = null;
let speaking = speechOffered && localStorage.getItem("hmarl-speak") === "on";
let lastSpoken = null;

function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs)) {
    if (key === "text") node.textContent = value;
    else if (key.startsWith("on")) node.addEventListener(key.slice(2), value);
    else node.setAttribute(key, value);
  }
  for (const child of children) if (child) node.append(child);
  return node;
}

// A POST whose answer is lost (the connection reset) is sent again, as it was: a reply carries its own
// idempotency key, so the server recognises a resend of one it already stored.
async function post(url, body, tries = 3) {
  for (let attempt = 1; ; attempt += 1) {
    let response;
    try {
      response = await fetch(url, {
        method: "POST",
        headers: { "Content-Type": "application/json", "X-CSRF-Token": csrf },
        body: JSON.stringify(body),
        credentials: "same-origin",
      });
    } catch (error) {
      if (attempt >= tries) throw Object.assign(new Error("the connection was lost: please try again"), { status: 0 });
      await new Promise((resolve) => setTimeout(resolve, 700 * attempt));
      continue;
    }
    return answer(response);
  }
}

function newKey() {
  const bytes = new Uint8Array(16);
  crypto.getRandomValues(bytes);
  return Array.from(bytes, (b) => b.toString(16).padStart(2, "0")).join("");
}

function announce(text) {
  if (!announcer) {
    announcer = el("div", { id: "announce", class: "visually-hidden", "aria-live": "polite", "aria-atomic": "true" });
    document.body.append(announcer);
  }
  if (text && text !== lastAnnounced) {
    lastAnnounced = text;
    announcer.textContent = text;
  }
}

async function answer(response) {
  let data = {};
  try { data = await response.json(); } catch (error) { data = { error: "the server's answer was not readable" }; }
  if (!response.ok) {
    throw Object.assign(new Error(data.error || response.statusText),
      { status: response.status, returnCode: data.return_code });
  }
  return data;
}

function problem(error) {
  const box = document.getElementById("problem") || el("p", { id: "problem", class: "problem", role: "alert" });
  box.textContent = error.status === 403 || error.status === 410
    ? `This session is no longer available (it expired or was withdrawn).${error.returnCode ? ` Please return the study with the code ${error.returnCode}.` : ""}`
    : error.status === 503 ? error.message : `That did not go through: ${error.message}`;
  main.prepend(box);
}

// A gesture is shown by its drawing and its description; the drawing is decoration (its button or caption
// names it once).
function picture(name, size) {
  return el("img", { src: `/gestures/${encodeURIComponent(name)}.svg`, alt: "", width: size, height: size * 1.25 });
}

function speak(text) {
  if (!speaking || !text || text === lastSpoken) return;
  lastSpoken = text;
  window.speechSynthesis.cancel();
  window.speechSynthesis.speak(new SpeechSynthesisUtterance(text));
}

function heading(view) {
  const g = view.game;
  return el("p", { class: "progress", text: g.practice ? "Practice game" : `Game ${g.number} of ${g.of}` });
}

function renderGame(view) {
  const shown = view.shown;
  const described = Object.fromEntries(view.gestures.map((g) => [g.name, g.description]));
  const made = shown.gesture || view.none_gesture;
  const robot = el("section", { class: "card robot", "aria-label": "the robot" },
    el("figure", {}, picture(made, 150),
      el("figcaption", { text: shown.gesture ? `The robot ${described[shown.gesture]}` : "The robot makes no gesture" })),
    el("div", { class: "bubble" }, el("p", { class: "said", text: shown.said || "" }),
      ...(shown.notes || []).map((n) => el("p", { class: "note", text: n }))));
  const history = el("ol", { class: "history" },
    ...view.lines.map((line) => el("li", {},
      el("span", { class: "who", text: "Robot: " }), el("span", { text: line.said || "" }),
      line.gesture ? el("span", { class: "made", text: ` (${described[line.gesture] || line.gesture})` }) : null,
      el("br"), el("span", { class: "who", text: "You: " }), el("span", { text: line.text || "(continue)" }),
      line.their_gesture ? el("span", { class: "made", text: ` (${described[line.their_gesture] || line.their_gesture})` }) : null)));
  let chosen = "";
  const choices = el("div", { class: "gestures", role: "radiogroup", "aria-label": "your gesture (optional)" });
  const buttons = [];
  const choose = (button, focus) => {
    chosen = button.dataset.gesture;
    for (const other of buttons) {
      const on = other === button;
      other.classList.toggle("selected", on);
      other.setAttribute("aria-checked", on ? "true" : "false");
      other.tabIndex = on ? 0 : -1;
    }
    if (focus) button.focus();
  };
  for (const gesture of view.gestures) {
    const value = gesture.name === view.none_gesture ? "" : gesture.name;
    const button = el("button", {
      type: "button", class: value === "" ? "gesture selected" : "gesture", role: "radio",
      "aria-checked": value === "" ? "true" : "false", "data-gesture": value, tabindex: value === "" ? "0" : "-1",
    }, picture(gesture.name, 56), el("span", { text: value === "" ? "no gesture" : gesture.description }));
    button.addEventListener("click", () => choose(button, false));
    button.addEventListener("keydown", (event) => {
      const step = { ArrowRight: 1, ArrowDown: 1, ArrowLeft: -1, ArrowUp: -1 }[event.key];
      if (!step) return;
      event.preventDefault();
      const at = buttons.indexOf(button);
      choose(buttons[(at + step + buttons.length) % buttons.length], true);
    });
    buttons.push(button);
    choices.append(button);
  }
  const acknowledge = view.acknowledge;
  const text = el("input", { id: "reply", type: "text", maxlength: "300", autocomplete: "off",
    placeholder: "Type your reply" });
  const send = el("button", { type: "submit", class: "primary", id: "send", text: acknowledge ? "Continue" : "Send" });
  let key = newKey();
  const form = el("form", { class: "card reply", onsubmit: async (event) => {
    event.preventDefault();
    send.disabled = true;
    try {
      render(await post(`/api/s/${token}/reply`, { text: acknowledge ? "" : text.value, gesture: chosen, key }));
    } catch (error) { send.disabled = false; problem(error); }
  } });
  if (!acknowledge) form.append(el("label", { for: "reply", text: "You say" }));
  if (view.made_up_name) {  // before the box, so that Tab goes on from the box to the gestures
    const name = view.made_up_name;
    form.append(el("p", { class: "hint", id: "name-hint" },
      el("span", { text: "Please give a made-up first name, not your own, for example " }),
      el("button", { type: "button", class: "link", onclick: () => { text.value = `My name is ${name}`; text.focus(); } },
        el("span", { text: name }))));
    text.setAttribute("aria-describedby", "name-hint");
  }
  if (!acknowledge) form.append(text);
  form.append(el("p", { class: "label", id: "gesture-label", text: "and you make the gesture (optional)" }), choices, send);
  // The instructions open the first game; once it has begun they stay below, folded, out of the way of Send.
  const how = view.instructions ? el("p", { text: view.instructions }) : null;
  const parts = [heading(view)];
  if (how && !view.lines.length) {
    parts.push(el("section", { class: "card instructions" }, el("h2", { text: "How to play" }), how));
  }
  parts.push(robot, form);
  if (history.children.length) parts.push(el("details", {}, el("summary", { text: "The dialogue so far" }), history));
  if (how && view.lines.length) parts.push(el("details", {}, el("summary", { text: "How to play" }), how));
  main.replaceChildren(...parts);
  (acknowledge ? send : text).focus();
  announce(shown.said ? `Robot: ${shown.said}` : null);
  speak(shown.said);
}

function renderQuestionnaire(view) {
  const form = el("form", { class: "card questionnaire" },
    el("h2", { text: view.game.practice ? "About the practice game" : "About this game" }));
  for (const item of view.items) {
    const low = `${item.name}-low`;
    const high = `${item.name}-high`;
    const legend = `${item.name}-legend`;
    const points = el("div", { class: "points" });
    for (let point = 1; point <= view.points; point += 1) {
      const ends = point === 1 ? low : point === view.points ? high : null;
      const input = el("input", { type: "radio", name: item.name, value: String(point), required: "",
        "aria-label": `${point} of ${view.points}`, ...(ends ? { "aria-describedby": ends } : {}) });
      points.append(el("label", {}, input, el("span", { text: String(point), "aria-hidden": "true" })));
    }
    const scale = el("div", { class: "scale", role: "radiogroup", "aria-labelledby": legend },
      el("div", { class: "ends", "aria-hidden": "false" }, el("span", { class: "end", id: low, text: `1: ${item.low}` }),
        el("span", { class: "end", id: high, text: `${view.points}: ${item.high}` })), points);
    form.append(el("fieldset", {}, el("legend", { id: legend, text: item.text }), scale));
  }
  const send = el("button", { type: "submit", class: "primary", text: "Continue" });
  form.append(send);
  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    const answers = {};
    for (const item of view.items) answers[item.name] = Number(new FormData(form).get(item.name));
    send.disabled = true;
    try { render(await post(`/api/s/${token}/answer`, { answers })); }
    catch (error) {
      if (error.status === 409) { refresh(); return; }  // a resend of answers already stored: show where it is
      send.disabled = false; problem(error);
    }
  });
  main.replaceChildren(heading(view), form);
  announce(view.game.practice ? "Questions about the practice game" : "Questions about this game");
}

function renderDone(view) {
  const parts = [el("h2", { text: "Thank you!" }), el("p", { text: "You have played every game. Your completion code:" }),
    el("p", { class: "code", text: view.completion_code }),
    el("p", { text: "Your own check code, which the researchers can match to your data:" }),
    el("p", { class: "check", text: view.check_code })];
  if (view.completion_url) {
    parts.push(el("p", {}, el("a", { class: "primary", href: view.completion_url, text: "Back to the study's platform" })));
  }
  main.replaceChildren(el("section", { class: "card done" }, ...parts));
  announce("Thank you! You have played every game.");
}

function footer() {
  const bar = el("footer", {});
  if (speechOffered) {
    const box = el("input", { type: "checkbox", id: "speak" });
    box.checked = speaking;
    box.addEventListener("change", () => {
      speaking = box.checked;
      localStorage.setItem("hmarl-speak", speaking ? "on" : "off");
    });
    bar.append(el("label", { for: "speak" }, box, el("span", { text: " Speak the robot's words" })));
  }
  bar.append(el("button", { type: "button", class: "withdraw", text: "Withdraw from the study", onclick: async () => {
    if (!window.confirm("Withdraw and delete everything you have given?")) return;
    try {
      const left = await post(`/api/s/${token}/withdraw`, {});
      const back = left.return_code ? ` Please return the study with the code ${left.return_code}.` : "";
      main.replaceChildren(el("section", { class: "card" }, el("p", { text: `You have withdrawn; your data were deleted.${back}` })));
      bar.remove();
    } catch (error) { problem(error); }
  } }));
  document.body.append(bar);
}

function render(view) {
  if (view.phase === "game") renderGame(view);
  else if (view.phase === "questionnaire") renderQuestionnaire(view);
  else if (view.phase === "done") renderDone(view);
}

async function refresh() {
  try { render(await answer(await fetch(`/api/s/${token}/view`, { credentials: "same-origin" }))); }
  catch (error) { problem(error); }
}

async function start() {
  const agree = document.getElementById("agree");
  if (agree) {
    agree.addEventListener("click", async () => {
      agree.disabled = true;
      try {
        const external = agree.dataset.external || null;
        const body = external ? { external_id: external, kept: JSON.parse(agree.dataset.kept || "{}"),
          ticket: agree.dataset.ticket } : {};
        const arrived = await post("/api/arrive", body, 1);  // not resent: a second arrival is another row
        window.location.assign(arrived.url);
      } catch (error) { agree.disabled = false; problem(error); }
    });
    return;
  }
  if (!token) return;
  footer();
  await refresh();
}

start();
