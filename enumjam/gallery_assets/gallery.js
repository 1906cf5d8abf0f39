// Sorting and filtering of the packing cards (plain JavaScript, no network, works from file://).
(function () {
  "use strict";
  var grid = document.getElementById("grid");
  if (!grid) { return; }
  var cards = Array.prototype.slice.call(grid.querySelectorAll(".card"));
  cards.forEach(function (c, i) { c.dataset.paper = String(i); });
  var $ = function (id) { return document.getElementById(id); };

  function num(card, key) {
    var v = card.dataset[key];
    return v === undefined || v === "" ? NaN : parseFloat(v);
  }

  function apply() {
    var key = $("sort").value;
    var desc = $("desc").checked;
    var stab = {};
    document.querySelectorAll("input.stab").forEach(function (b) { stab[b.value] = b.checked; });
    var rat = $("rattlers").value;
    var minc = parseFloat($("mincount").value) || 0;
    // which pass the count filter reads: the select where the catalog has both, else the page's own
    var ckey = $("countpass") ? $("countpass").value : ($("mincount").dataset.key || "count");
    var lampos = $("lampos") ? $("lampos").checked : false;
    var shown = 0;
    cards.forEach(function (c) {
      var nr = num(c, "nr");
      var ok = stab[c.dataset.stab] !== false &&
        (rat === "any" || (rat === "none" ? nr === 0 : nr > 0)) &&
        num(c, ckey) >= minc &&
        (!lampos || c.dataset.lampos === "1");
      c.classList.toggle("hidden", !ok);
      if (ok) { shown += 1; }
    });
    var sorted = cards.slice().sort(function (a, b) {
      var x = num(a, key), y = num(b, key);
      if (isNaN(x) && isNaN(y)) { return num(a, "paper") - num(b, "paper"); }
      if (isNaN(x)) { return 1; }
      if (isNaN(y)) { return -1; }
      return desc ? y - x : x - y;
    });
    sorted.forEach(function (c) { grid.appendChild(c); });
    $("shown").textContent = shown + " of " + cards.length + " shown";
  }

  document.querySelectorAll("#controls input, #controls select").forEach(function (el) {
    el.addEventListener("change", apply);
    el.addEventListener("input", apply);
  });
  apply();
})();
