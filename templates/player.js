// vrmlgen player: play/pause, a time slider that scrubs, speed, loop and the current time.
// The page drives the interpolators itself (the world's TimeSensor is switched off), so the run
// starts at t = 0 when the page opens and any time can be shown exactly.
function vrmlgenPlayer(adapter, options) {
  var duration = options.duration, t = 0, playing = true, last = null;
  var ui = {
    play: document.getElementById("vrmlgen-play"), time: document.getElementById("vrmlgen-time"),
    slider: document.getElementById("vrmlgen-slider"), speed: document.getElementById("vrmlgen-speed"),
    loop: document.getElementById("vrmlgen-loop"), clock: document.getElementById("vrmlgen-clock")
  };
  ui.slider.max = duration;
  ui.loop.checked = options.loop;
  function show(time) {
    t = Math.min(Math.max(time, 0), duration);
    adapter.setFraction(duration > 0 ? t / duration : 0);
    ui.slider.value = t;
    ui.time.textContent = t.toFixed(2) + " / " + duration.toFixed(2) + " s";
  }
  function frame(now) {
    if (playing && last !== null) {
      var next = t + (now - last) / 1000 * parseFloat(ui.speed.value);
      if (next >= duration) {
        if (ui.loop.checked) next = next % duration; else { next = duration; setPlaying(false); }
      }
      show(next);
    }
    last = now;
    window.requestAnimationFrame(frame);
  }
  function setPlaying(on) {
    playing = on;
    ui.play.textContent = on ? "Pause" : "Play";
  }
  ui.play.addEventListener("click", function () {
    if (!playing && t >= duration) show(0);
    setPlaying(!playing);
  });
  ui.slider.addEventListener("input", function () { show(parseFloat(ui.slider.value)); });
  adapter.stopClock();
  show(0);
  window.requestAnimationFrame(frame);
  window.vrmlgen = { show: show, pause: function () { setPlaying(false); }, play: function () { setPlaying(true); },
                     time: function () { return t; }, duration: duration };
}

// A page whose viewer did not load says so where the scene would be, instead of an empty view.
function vrmlgenFailed(message) {
  var note = document.createElement("p");
  note.id = "vrmlgen-error";
  note.setAttribute("role", "alert");
  note.style.cssText = "padding: 1em; border: 2px solid #b00; color: #b00; max-width: 40em";
  note.textContent = message;
  var world = document.getElementById("vrmlgen-world");
  world.parentNode.insertBefore(note, world);
  world.style.display = "none";
  document.querySelector(".vrmlgen-player").style.display = "none";
}
