"""What a person would check on a workbench page, as functions over a Playwright page."""

from __future__ import annotations

#: JavaScript: the 3D view's canvas is on top at every point of a grid over its drawn box (nothing lies
#: over it), and nothing around or in the workbench scrolls sideways. Returns a list of what is wrong.
LAYOUT_PROBLEMS = """() => {
  const problems = [];
  const canvas = document.querySelector('.workbench-view canvas');
  if (!canvas) return ['no canvas'];
  canvas.scrollIntoView({block: 'nearest', inline: 'nearest'});
  const r = canvas.getBoundingClientRect();
  if (r.width < 100 || r.height < 75) problems.push(`canvas only ${r.width} x ${r.height}`);
  const top = Math.max(r.top, 0), bottom = Math.min(r.bottom, window.innerHeight);
  const left = Math.max(r.left, 0), right = Math.min(r.right, window.innerWidth);
  if (right - left < r.width - 1) problems.push(`canvas ${r.left}..${r.right} does not fit the window's ${window.innerWidth} px`);
  for (let i = 1; i < 10; i++) for (let j = 1; j < 10; j++) {
    const x = left + (right - left) * i / 10, y = top + (bottom - top) * j / 10;
    const hit = document.elementFromPoint(x, y);
    if (hit !== canvas) problems.push(`(${x.toFixed(0)}, ${y.toFixed(0)}) is covered by ${hit ? hit.tagName + '.' + hit.className : 'nothing'}`);
  }
  // the view's ancestors (a sideways scroll bar under the workbench) and everything in the workbench;
  // not the notebook's own code editors, whose long lines scroll as they should
  const ancestors = [];
  for (let el = canvas.parentElement; el; el = el.parentElement) ancestors.push(el);
  const bench = canvas.closest('.workbench') || canvas.closest('.jp-OutputArea-output') || document.body;
  for (const el of new Set([document.scrollingElement, ...ancestors, ...bench.querySelectorAll('*')])) {
    const style = getComputedStyle(el);
    const scrolls = el === document.scrollingElement || ['auto', 'scroll'].includes(style.overflowX);
    if (scrolls && el.scrollWidth > el.clientWidth + 1 && el.clientWidth > 0)
      problems.push(`${el.tagName}.${el.className} scrolls sideways (${el.scrollWidth} > ${el.clientWidth})`);
  }
  return problems.slice(0, 12);
}"""


def layout_problems(page) -> list[str]:
    return page.evaluate(LAYOUT_PROBLEMS)


def canvas_aspect(page) -> float:
    box = page.locator(".workbench-view canvas").first.bounding_box()
    return box["width"] / box["height"]
