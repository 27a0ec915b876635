"""The style sheet of ``report.html`` (:mod:`fabgen.export.html`), inlined in the page."""

from __future__ import annotations

from fabgen.palette import BACKGROUND, CURVE_COLOR, css_hex

__all__ = ["CSS"]

# $stage: the 3D view's background, $curve: the input curve's key (the palette's colours)
_CSS = """
:root{--ink:#1f2328;--muted:#6a717b;--line:#e2e2dc;--bg:#f4f4f0;--card:#fff}
*{box-sizing:border-box}
body{margin:0;padding:24px 28px 40px;background:var(--bg);color:var(--ink);
font:14px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,Helvetica,Arial,sans-serif}
h1{margin:0;font-size:24px;font-weight:650;letter-spacing:-.01em}
h2{margin:0 0 10px;font-size:15px;font-weight:650}
h2 small{font-weight:400;color:var(--muted);margin-left:6px}
.fg-head{display:flex;justify-content:space-between;align-items:flex-start;gap:16px;
max-width:1400px;margin:0 auto 16px}
.fg-sub{margin:4px 0 0;color:var(--muted)}
.fg-pill{padding:5px 12px;border-radius:999px;font-weight:600;white-space:nowrap}
.fg-ok{background:#dcf1df;color:#1d6b2c}.fg-bad{background:#fbdcdc;color:#9b1c1c}
.fg-warn{max-width:1400px;margin:0 auto 16px;background:#fff7dd;border:1px solid #f0d98a;
border-radius:10px;padding:10px 16px}
.fg-warn h2{margin:0 0 4px}.fg-warn ul{margin:0;padding-left:18px}
.fg-grid{display:grid;grid-template-columns:minmax(0,3fr) minmax(0,2fr);gap:16px;
max-width:1400px;margin:0 auto;align-items:start}
.fg-col{display:flex;flex-direction:column;gap:16px;min-width:0}
.fg-files{grid-column:1/-1;display:grid;grid-template-columns:minmax(0,1fr) minmax(0,3fr);
gap:8px 24px}
@media (max-width:1000px){.fg-grid,.fg-files{grid-template-columns:minmax(0,1fr)}}
.fg-what{color:var(--muted);font-size:12px}
.fg-small{font-size:12px}
.fg-val{white-space:nowrap}
.fg-card{background:var(--card);border:1px solid var(--line);border-radius:12px;padding:16px 18px;
box-shadow:0 1px 2px rgba(0,0,0,.04);min-width:0}
.fg-stage{position:relative;border-radius:8px;overflow:hidden;background:$stage;
border:1px solid var(--line)}
#fg-canvas{display:block;width:100%;height:min(62vh,560px);min-height:320px;cursor:grab;
touch-action:none}
#fg-canvas:active{cursor:grabbing}
.fg-hint{position:absolute;left:10px;bottom:8px;font-size:12px;color:var(--muted);
pointer-events:none}
.fg-readout{position:absolute;left:10px;top:8px;font-size:13px;background:rgba(255,255,255,.85);
padding:4px 8px;border-radius:6px;pointer-events:none;font-variant-numeric:tabular-nums}
.fg-readout b{font-size:16px}
.fg-readout .fg-hit{color:#b0128f;font-weight:600}
.fg-controls{display:flex;align-items:center;gap:8px;margin-top:12px}
.fg-btn{font:inherit;border:1px solid #cfcfc8;background:#fff;border-radius:8px;padding:6px 11px;
cursor:pointer;white-space:nowrap}.fg-btn:hover{background:#f2f2ee}
.fg-primary{background:#1f2328;color:#fff;border-color:#1f2328;min-width:86px}
.fg-primary:hover{background:#3a4048}
.fg-slider{position:relative;flex:1;padding-bottom:26px;margin-top:22px}
.fg-slider input{-webkit-appearance:none;appearance:none;display:block;width:100%;height:6px;
margin:0;background:transparent;outline:none;position:relative;z-index:2}
.fg-slider input:focus-visible::-webkit-slider-thumb{box-shadow:0 0 0 3px #9cc3f5}
.fg-slider input::-webkit-slider-thumb{-webkit-appearance:none;width:16px;height:16px;
border-radius:50%;background:#1f2328;border:2px solid #fff;box-shadow:0 0 0 1px #1f2328;
cursor:pointer}
.fg-slider input::-moz-range-thumb{width:14px;height:14px;border-radius:50%;background:#1f2328;
border:2px solid #fff}
.fg-marks{position:absolute;left:8px;right:8px;top:0;bottom:0;pointer-events:none;z-index:1}
.fg-marks span{position:absolute}
.fg-base{left:-8px!important;right:-8px;top:0;height:6px;background:#deded8;border-radius:3px}
.fg-tick{top:9px;width:1px;height:6px;background:#a3a39b}
.fg-free-band{top:0;height:6px;background:#9ad6a8}
.fg-hit-band{top:0;height:6px;background:#d7191c}
.fg-dmark{top:-21px;transform:translateX(-50%);font-size:11px;color:#1f2328;white-space:nowrap}
.fg-dmark:after{content:"";position:absolute;left:50%;top:14px;margin-left:-4px;border:4px solid
transparent;border-top-color:#1f2328}
.fg-alabel{top:16px;transform:translateX(-50%);font-size:11px;color:var(--muted)}
.fg-legend{display:flex;flex-wrap:wrap;gap:6px 16px;margin-top:4px;font-size:12px;color:#3d434b}
.fg-key{display:inline-flex;align-items:center;gap:3px}
.fg-key i{display:inline-block;width:14px;height:14px;border-radius:3px;border:1px solid
rgba(0,0,0,.15)}
.fg-key i.fg-line{height:3px;width:20px;border:0;background:$curve;border-radius:2px}
.fg-note{color:var(--muted)}
.fg-cp-svg{background:#fff;border:1px solid var(--line);border-radius:8px;padding:8px;
display:flex;justify-content:center}
.fg-cp-svg svg{width:100%;height:auto;max-height:72vh}
.fg-plot-svg{width:100%;height:auto;font-size:11px;fill:#4a5058}
.fg-muted{color:var(--muted)}
table{border-collapse:collapse;width:100%}
th,td{text-align:left;padding:7px 10px;border-bottom:1px solid var(--line);vertical-align:top}
th{font-weight:600;color:var(--muted);font-size:12px;text-transform:uppercase;letter-spacing:.04em}
.fg-val{font-variant-numeric:tabular-nums;font-family:ui-monospace,SFMono-Regular,Menlo,monospace;
font-size:13px}
.fg-pass,.fg-fail,.fg-na{display:inline-block;padding:1px 9px;border-radius:999px;font-size:12px;
font-weight:600}
.fg-pass{background:#dcf1df;color:#1d6b2c}.fg-fail{background:#fbdcdc;color:#9b1c1c}
.fg-na{background:#ececea;color:#60656d}
.fg-files ul{margin:0;padding-left:0;list-style:none}.fg-files li{margin:0 0 6px}
.fg-files li .fg-what{display:block}.fg-files a{color:#1b5fb5}
pre{background:#f7f7f4;border:1px solid var(--line);border-radius:8px;padding:10px 12px;
overflow:auto;font:12.5px/1.5 ui-monospace,SFMono-Regular,Menlo,monospace;margin:0;max-height:420px}
.fg-toggles{display:flex;flex-wrap:wrap;align-items:center;gap:6px 16px;margin-top:8px;
font-size:13px}
.fg-toggles label{display:inline-flex;align-items:center;gap:5px;cursor:pointer}
.fg-toggles input:disabled+span{color:var(--muted)}
.fg-key i.fg-mtn{height:3px;width:20px;border:0;background:#d62728}
.fg-key i.fg-vly{height:3px;width:20px;border:0;background:#1f77b4}
"""
CSS = _CSS.replace("$stage", css_hex(BACKGROUND)).replace("$curve", css_hex(CURVE_COLOR))
