// The protocol's forms for the 3-D page (consent, demographics, questionnaires), built from what the server
// sends (/study/join's consent text and demographics form, /study/questionnaire's items and scale), so the
// 3-D page runs the whole protocol on a headset's browser too. Each resolves once the server stored it.
"use strict";
(function () {
  function el(tag, attrs = {}, ...kids) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
    for (const k of kids) e.append(k instanceof Node ? k : document.createTextNode(String(k)));
    return e;
  }

  // Show `form` in `box`; on submit call `send()`; resolve when it succeeds, show its error otherwise.
  function run(box, form, send) {
    return new Promise((resolve) => {
      const msg = el("div", { class: "status error", id: "form-error" });
      form.append(msg);
      box.replaceChildren(form);
      form.addEventListener("submit", async (ev) => {
        ev.preventDefault();
        msg.textContent = "";
        try {
          const r = await send();
          box.replaceChildren();
          resolve(r);
        } catch (e) { msg.textContent = String(e.message || e); }
      });
    });
  }

  function consent(box, ros, key, info) {
    const no = el("button", { id: "consent-decline", type: "button" }, "I do not agree");
    const form = el("form", { id: "consent" }, el("h2", {}, "Consent"), el("p", { class: "consent-text" }, info.consent_text),
      el("button", { id: "consent-agree", type: "submit" }, "I agree"), " ", no);
    no.addEventListener("click", () => {  // nothing is sent: without consent nothing may be stored
      box.replaceChildren(el("p", { id: "declined" }, "Without consent the study cannot start. Thank you; you may close this page."));
    });
    return run(box, form, () => ros.call("/study/consent", { key, agree: true }));
  }

  function demographics(box, ros, key, info) {
    const form = el("form", { id: "demographics" }, el("h2", {}, "About you"));
    for (const f of info.demographics_form) {
      const sel = el("select", { id: `demo-${f.field}`, name: f.field }, el("option", { value: "" }, "–"));
      for (const o of f.options) sel.append(el("option", { value: o }, o));
      form.append(el("p", {}, el("label", {}, `${f.label} `, sel)));
    }
    form.append(el("button", { id: "demo-submit", type: "submit" }, "Continue"));
    return run(box, form, () => {
      const args = { key };
      for (const f of info.demographics_form) args[f.field] = form.querySelector(`#demo-${f.field}`).value;
      const missing = info.demographics_form.find((f) => !args[f.field]);
      if (missing) throw new Error(`please answer "${missing.label}"`);
      return ros.call("/study/demographics", args);
    });
  }

  async function questionnaire(box, ros, key, step) {
    const q = await ros.call("/study/questionnaire", { key, instrument: step.instrument });
    const form = el("form", { id: `q-${q.instrument}` }, el("h2", {}, q.title), el("p", {}, q.instructions));
    for (const it of q.items) {
      const sel = el("select", { id: `q-${it.id}`, name: it.id }, el("option", { value: "" }, "–"));
      for (let v = q.scale.min; v <= q.scale.max; v += q.scale.step) sel.append(el("option", { value: String(v) }, String(v)));
      form.append(el("p", {}, el("label", {}, `${it.text} `, el("small", {}, `(${q.scale.min} = ${it.anchors[0]}, ${q.scale.max} = ${it.anchors[1]}) `), sel)));
    }
    form.append(el("button", { id: "q-submit", type: "submit" }, "Continue"));
    return run(box, form, () => {
      const answers = {};
      for (const it of q.items) {
        const v = form.querySelector(`#q-${it.id}`).value;
        if (v === "") throw new Error(`please answer: ${it.text}`);
        answers[it.id] = parseInt(v, 10);
      }
      return ros.call("/study/answer", { key, instrument: q.instrument, session: step.session, answers });
    });
  }

  window.StudyForms = { consent, demographics, questionnaire };
})();
