// The participant's page of `hmarl serve`: the consent button, the game, the questionnaire, the end.
// Everything shown comes from the server's view (/api/s/TOKEN/view) and is set as text, never as markup.
"use strict";

const meta = (name) => document.querySelector(`meta[name="${name}"]`).content;
const csrf = meta("hmarl-csrf");
const token = meta("hmarl-token");
const speechOffered = meta("hmarl-speech") === "on" && "speechSynthesis" in window;
const main = document.getElementById("main");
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

async function post(url, body) {
  const response = await fetch(url, {
    method: "POST",
    headers: { "Content-Type": "application/json", "X-CSRF-Token": csrf },
    body: JSON.stringify(body),
    credentials: "same-origin",
  });
  return answer(response);
}

async function answer(response) {
  let data = {};
  try { data = await response.json(); } catch (error) { data = { error: "the server's answer was not readable" }; }
  if (!response.ok) throw Object.assign(new Error(data.error || response.statusText), { status: response.status });
  return data;
}

function problem(error) {
  const box = document.getElementById("problem") || el("p", { id: "problem", class: "problem", role: "alert" });
  box.textContent = error.status === 403 || error.status === 410
    ? "This session is no longer available (it expired or was withdrawn)."
    : `That did not go through: ${error.message}`;
  main.prepend(box);
}

// Long gesture names (StandingWithArmsBack) may break between their words.
const words = (name) => name.replace(/([a-z])([A-Z])/g, "$1\u200b$2");

function picture(name, size) {
  return el("img", { src: `/gestures/${encodeURIComponent(name)}.svg`, alt: name, width: size, height: size * 1.25 });
}

function understoodNotes(notes) {
  return notes.filter((n) => !n.startsWith("reward"));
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
  const robot = el("section", { class: "card robot", "aria-live": "polite" },
    el("figure", {}, shown.gesture ? picture(shown.gesture, 150) : picture(view.none_gesture, 150),
      el("figcaption", { text: shown.gesture ? words(shown.gesture) : "no gesture" })),
    el("div", { class: "bubble" }, el("p", { class: "said", text: shown.said || "" }),
      ...understoodNotes(shown.notes || []).map((n) => el("p", { class: "note", text: n }))));
  const history = el("ol", { class: "history" },
    ...view.lines.map((line) => el("li", {},
      el("span", { class: "who", text: "Robot: " }), el("span", { text: line.said || "" }),
      line.gesture ? el("span", { class: "made", text: ` (${line.gesture})` }) : null,
      el("br"), el("span", { class: "who", text: "You: " }), el("span", { text: line.text }),
      line.their_gesture ? el("span", { class: "made", text: ` (${line.their_gesture})` }) : null)));
  let chosen = "";
  const choices = el("div", { class: "gestures", role: "radiogroup", "aria-label": "your gesture" });
  for (const name of view.gestures) {
    const value = name === view.none_gesture ? "" : name;
    const button = el("button", {
      type: "button", class: value === "" ? "gesture selected" : "gesture", role: "radio",
      "aria-checked": value === "" ? "true" : "false", "data-gesture": value,
      onclick: () => {
        chosen = value;
        for (const other of choices.children) {
          const on = other === button;
          other.classList.toggle("selected", on);
          other.setAttribute("aria-checked", on ? "true" : "false");
        }
      },
    }, picture(name, 56), el("span", { text: value === "" ? "no gesture" : words(name) }));
    choices.append(button);
  }
  const text = el("input", { id: "reply", type: "text", maxlength: "300", autocomplete: "off",
    placeholder: "Type your reply", "aria-label": "your reply" });
  const send = el("button", { type: "submit", class: "primary", text: "Send" });
  const form = el("form", { class: "card reply", onsubmit: async (event) => {
    event.preventDefault();
    send.disabled = true;
    try { render(await post(`/api/s/${token}/reply`, { text: text.value, gesture: chosen })); }
    catch (error) { send.disabled = false; problem(error); }
  } }, el("label", { for: "reply", text: "You say" }), text,
    el("p", { class: "label", text: "and you make the gesture" }), choices, send);
  main.replaceChildren(heading(view), robot, form, history.children.length ? el("details", {},
    el("summary", { text: "The dialogue so far" }), history) : "");
  text.focus();
  speak(shown.said);
}

function renderQuestionnaire(view) {
  const form = el("form", { class: "card questionnaire" },
    el("h2", { text: view.game.practice ? "About the practice game" : "About this game" }));
  for (const item of view.items) {
    const scale = el("div", { class: "scale", role: "radiogroup", "aria-label": item.text },
      el("span", { class: "end", text: item.low }));
    for (let point = 1; point <= view.points; point += 1) {
      scale.append(el("label", {}, el("input", { type: "radio", name: item.name, value: String(point), required: "" }),
        el("span", { text: String(point) })));
    }
    scale.append(el("span", { class: "end", text: item.high }));
    form.append(el("fieldset", {}, el("legend", { text: item.text }), scale));
  }
  const send = el("button", { type: "submit", class: "primary", text: "Continue" });
  form.append(send);
  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    const answers = {};
    for (const item of view.items) answers[item.name] = Number(new FormData(form).get(item.name));
    send.disabled = true;
    try { render(await post(`/api/s/${token}/answer`, { answers })); }
    catch (error) { send.disabled = false; problem(error); }
  });
  main.replaceChildren(heading(view), form);
}

function renderDone(view) {
  main.replaceChildren(el("section", { class: "card done" },
    el("h2", { text: "Thank you!" }), el("p", { text: "You have played every game. Your completion code:" }),
    el("p", { class: "code", text: view.completion_code })));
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
      await post(`/api/s/${token}/withdraw`, {});
      main.replaceChildren(el("section", { class: "card" }, el("p", { text: "You have withdrawn; your data were deleted." })));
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

async function start() {
  const agree = document.getElementById("agree");
  if (agree) {
    agree.addEventListener("click", async () => {
      agree.disabled = true;
      try {
        const external = agree.dataset.external || null;
        const arrived = await post("/api/arrive", external ? { external_id: external } : {});
        window.location.assign(arrived.url);
      } catch (error) { agree.disabled = false; problem(error); }
    });
    return;
  }
  if (!token) return;
  footer();
  try { render(await answer(await fetch(`/api/s/${token}/view`, { credentials: "same-origin" }))); }
  catch (error) { problem(error); }
}

start();
