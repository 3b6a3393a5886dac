"""The set-up server: a viser app on localhost with the six steps, their navigation and the status line.

`serve` starts it. Every GUI callback runs through `SetupApp.callback`: one lock serialises them, and a
`JaxplanError` they raise (a bad value: the library's own message) is shown in the status line instead of
being lost in a log. "Next" copies the step's controls into the draft and advances only when the step checks
out (`jaxplan.setup_app.validate.Workbench.check`). Long work (planning the sample targets, generating the
grid) runs in one background thread at a time, while the navigation is disabled.
"""

from __future__ import annotations

import contextlib
import functools
import html
import os
import threading
import time
import traceback
from pathlib import Path

import numpy as np
import viser

from jaxplan.errors import JaxplanError
from jaxplan.setup_app.preview import ReachabilityPreview, live_robot
from jaxplan.setup_app.scene_view import SceneView
from jaxplan.setup_app.state import CellDraft, OutputDir
from jaxplan.setup_app.steps import STEP_CLASSES
from jaxplan.setup_app.validate import STEP_TITLES, STEPS, Workbench, draft_from_cell, indicators, new_draft

STATUS_COLORS = {"error": "#c92a2a", "warning": "#d9480f", "info": "#495057", "ok": "#2b8a3e"}


class SetupApp:
    """The app's state and navigation (the GUI controls are in `jaxplan.setup_app.steps`)."""

    def __init__(self, server: viser.ViserServer, draft: CellDraft, out: OutputDir):
        self.server, self.draft, self.out = server, draft, out
        self.bench = Workbench(out)
        self.lock = threading.RLock()
        self._local = threading.local()
        self.cell = None
        self.preview: ReachabilityPreview | None = None
        self.view = SceneView(server)
        self._busy: str | None = None
        self._status_serial, self._status_kind = 0, ""
        self._preview_event = threading.Event()
        self._closed = False
        gui = server.gui
        gui.configure_theme(control_width="large", show_share_button=False)
        self.header = gui.add_markdown("", order=0)
        self.steps = [cls(self, order=10 + i) for i, cls in enumerate(STEP_CLASSES)]
        self.status = gui.add_html("", order=100)
        self.back = gui.add_button("Back", order=110)
        self.next = gui.add_button("Next", order=111, color="blue")
        self.index = 0

        @self.back.on_click
        @self.callback
        def _(_):
            self.steps[self.index].read()
            self.goto(self.index - 1)

        @self.next.on_click
        @self.callback
        def _(_):
            self.advance()

        threading.Thread(target=self._preview_worker, name="setup-preview", daemon=True).start()
        self.reload()
        self._camera()
        self.goto(0)

    # -- callbacks ---------------------------------------------------------------------------------

    @contextlib.contextmanager
    def quiet(self):
        """Set controls without running their callbacks (viser runs them synchronously in this thread)."""
        self._local.quiet = getattr(self._local, "quiet", 0) + 1
        try:
            yield
        finally:
            self._local.quiet -= 1

    def callback(self, fn):
        """A GUI callback: skipped while `quiet`, serialised, and its `JaxplanError` shown in the status line."""

        @functools.wraps(fn)
        def wrapped(*args, **kwargs):
            if getattr(self._local, "quiet", 0):
                return None
            with self.lock:
                serial = self._status_serial
                try:
                    out = fn(*args, **kwargs)
                    if self._status_serial == serial and self._status_kind == "error":
                        self.clear_status()  # the last error was about an earlier value: this one went through
                    return out
                except JaxplanError as e:
                    self.set_status("error", str(e))
                except Exception as e:  # a bug: say so in the page and keep the traceback on the console
                    traceback.print_exc()
                    self.set_status("error", f"internal error: {type(e).__name__}: {e}")
            return None

        return wrapped

    def set_status(self, kind: str, text: str) -> None:
        color = STATUS_COLORS[kind]
        self._status_serial += 1
        self._status_kind = kind if text else ""
        self.status.content = (f'<div data-status="{kind}" style="color:{color}; font-size:0.85em; white-space:pre-wrap; '
                               f'overflow-wrap:anywhere">{html.escape(text)}</div>') if text else ""

    def clear_status(self) -> None:
        self.set_status("info", "")

    # -- the cell ----------------------------------------------------------------------------------

    def reload(self) -> None:
        """Load the draft through the library and update what depends on it (robot, environment, preview)."""
        old = self.cell
        cell = self.bench.load(self.draft)
        self.cell = cell
        task_robot = cell.task_robot(self.draft.task.name)
        if old is None or old.robot.model_hash != cell.robot.model_hash:
            self.view.set_robot(cell.robot)
            self.preview = ReachabilityPreview(task_robot)
            threading.Thread(target=self._warm_up, args=(cell, self.preview), name="setup-warm-up", daemon=True).start()
        else:
            self.preview.set_robot(task_robot)
        if old is None or old.environment_digest() != cell.environment_digest():
            self.view.set_environment(cell)
        self.clear_status()

    def _warm_up(self, cell, preview: ReachabilityPreview) -> None:
        """Compile, while the user is still on the first steps, what the later ones call on every change: the
        preview's padded sizes and the configuration indicators."""
        try:
            preview.warm_up()
            task = self.draft.task.name
            indicators(cell, task, np.asarray(cell.task(task).q_initial))
        except Exception:  # a warm-up is an optimisation: its failure shows when the step itself runs
            traceback.print_exc()

    def change_robot(self, robot: str) -> None:
        """Another robot: a new task for it (its configurations, restrictions, default workspace), the cell's
        name, mount and environment kept; the cell's other tasks (for the old robot) are dropped."""
        old = self.draft
        new = new_draft(robot, old.name)
        new.mount_xyz, new.mount_yaw, new.objects, new.mesh_pitch = old.mount_xyz, old.mount_yaw, old.objects, old.mesh_pitch
        new.task.name = old.task.name
        self.draft = new
        try:
            self.reload()
        except JaxplanError:
            self.draft = old
            raise
        self.steps[self.index].enter()
        if old.other_tasks:
            self.set_status("warning", f"robot changed: the cell's other tasks {[t['name'] for t in old.other_tasks]} "
                                       "were for the previous robot and are dropped")

    def show_q(self, q, bad_spheres=None) -> np.ndarray:
        """Pose the drawn robot (the task's) at ``q``; returns the tool pose."""
        robot = live_robot(self.cell.task_robot(self.draft.task.name))
        return self.view.show_configuration(robot, np.asarray(q, np.float64), bad_spheres)

    # -- navigation --------------------------------------------------------------------------------

    def goto(self, index: int) -> None:
        index = max(0, min(index, len(self.steps) - 1))
        self.steps[self.index].leave()
        self.steps[self.index].folder.visible = False
        self.index = index
        step = self.steps[index]
        step.folder.visible = True
        step.enter()
        self.back.disabled = index == 0 or self._busy is not None
        self.next.visible = index < len(self.steps) - 1
        marks = " · ".join(f"**{k + 1} {STEP_TITLES[s]}**" if k == index else f"{k + 1} {STEP_TITLES[s]}"
                           for k, s in enumerate(STEPS))
        self.header.content = f"### Step {index + 1} of {len(STEPS)}: {STEP_TITLES[STEPS[index]]}\n\n{marks}"

    def advance(self) -> None:
        """Next: the step's controls into the draft, the step checked, then the next step (or the error)."""
        step = self.steps[self.index]
        step.read()
        self.reload()
        _, notes = self.bench.check(step.name, self.draft)
        self.goto(self.index + 1)
        if notes:
            self.set_status("warning", "\n".join(notes))

    # -- background work ---------------------------------------------------------------------------

    def run_background(self, what: str, fn, *args) -> None:
        """Run ``fn(*args)`` in a thread (one at a time), navigation disabled meanwhile, errors shown."""
        if self._busy is not None:
            raise _busy_error(self._busy)
        self._busy = what
        self.back.disabled = self.next.disabled = True
        self.set_status("info", f"{what} …")

        def work():
            try:
                fn(*args)
            except JaxplanError as e:
                self.set_status("error", str(e))
            except Exception as e:
                traceback.print_exc()
                self.set_status("error", f"internal error: {type(e).__name__}: {e}")
            else:
                if self.status.content and 'data-status="info"' in self.status.content:
                    self.set_status("ok", f"{what}: done")
            finally:
                self._busy = None
                self.back.disabled = self.index == 0
                self.next.disabled = False

        threading.Thread(target=work, name="setup-work", daemon=True).start()

    def request_preview(self) -> None:
        """Recompute the pose-grid preview soon (the worker coalesces a burst of requests)."""
        self._preview_event.set()

    def _preview_worker(self) -> None:
        from jaxplan.errors import WorkspaceError
        from jaxplan.workspace import Region, WorkspaceSpec

        ws = next(s for s in self.steps if s.name == "workspace")
        while True:
            self._preview_event.wait()
            time.sleep(0.05)  # let a drag's burst of updates arrive
            self._preview_event.clear()
            if self._closed:
                return
            with self.lock:
                t = self.draft.task
                preview = self.preview
                try:
                    regions = tuple(Region(**r.to_dict()) for r in t.regions)
                    spec = WorkspaceSpec(name=t.name or "task", regions=regions, step_xy=t.step_xy, step_z=t.step_z,
                                         yaw_samples=t.yaw_samples, yaw_offset=t.yaw_offset, symmetry=t.symmetry)
                except (JaxplanError, TypeError) as e:
                    ws.show_preview(str(e), False)
                    self.view.set_preview(None)
                    continue
            try:
                res = preview.compute(spec)
            except WorkspaceError as e:
                ws.show_preview(str(e), False)
                self.view.set_preview(None)
                continue
            except Exception as e:
                traceback.print_exc()
                ws.show_preview(f"internal error: {type(e).__name__}: {e}", False)
                continue
            if self._closed:
                return
            self.view.set_preview(res)
            ws.show_preview(f"preview: {res.counts()} ({res.seconds * 1000:.0f} ms)", True)

    def close(self) -> None:
        """Stop the preview worker and the server."""
        self._closed = True
        self._preview_event.set()
        self.server.stop()

    def _camera(self) -> None:
        """Look at the arm and the task's regions from the front right."""
        lo = np.min([r.bounds()[0] for r in self.draft.task.regions], 0)
        hi = np.max([r.bounds()[1] for r in self.draft.task.regions], 0)
        base = np.asarray(self.draft.mount_xyz, float) + [0.0, 0.0, 0.4]
        target = (base + (lo + hi) / 2) / 2
        dist = max(2.0, 1.6 * float(np.linalg.norm(hi - lo)), 2.2 * float(np.linalg.norm((lo + hi) / 2 - base)))
        view = np.array([0.72, -0.5, 0.48])
        right = np.array([0.5, 0.72, 0.0]) / np.hypot(0.5, 0.72)  # screen right: the GUI panel covers that side
        cam = self.server.initial_camera
        cam.look_at = tuple(target + 0.22 * dist * right)
        cam.position = tuple(target + 0.22 * dist * right + dist * view)


def _busy_error(what: str) -> JaxplanError:
    from jaxplan.errors import InvalidInput

    return InvalidInput(f"busy: still {what}")


def serve(cell: str | os.PathLike | None = None, out_dir: str | os.PathLike = "setup_out", host: str = "127.0.0.1",
          port: int = 8080, *, task: str | None = None, robot: str = "ur10", block: bool = True) -> SetupApp:
    """Start the set-up app on ``http://host:port`` (port 0: any free port) for ``cell`` (a cell file) or a new
    cell for ``robot``; everything it writes goes into ``out_dir``. Blocks until Ctrl-C unless ``block`` is False
    (then the running app is returned; ``app.close()`` ends it)."""
    from jaxplan.workdir import use_compilation_cache

    use_compilation_cache()
    draft = draft_from_cell(Path(cell), task) if cell is not None else new_draft(robot)  # checked before any write
    out = OutputDir(out_dir)
    out.ensure()
    server = viser.ViserServer(host=host, port=port, label="jaxplan set-up", verbose=False)
    try:
        app = SetupApp(server, draft, out)
    except BaseException:
        server.stop()
        raise
    print(f"jaxplan setup: http://{host}:{server.get_port()} (output directory {out.root})", flush=True)
    if not block:
        return app
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        app.close()
    return app


__all__ = ["SetupApp", "serve"]
