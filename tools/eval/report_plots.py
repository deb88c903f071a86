"""The report's figures: error against time (a Pareto view, one line per method through
its spp), light sampling off against on, error over the frames, the recovery of revealed
pixels, and an image strip per scene and path."""
import os

import numpy as np

import evalkit as ek

# One colour and marker per series, the same in every figure.
SERIES = [
    # (name, match, colour, marker)
    ("no accumulation", lambda r: r["accumulate"] == "none", "tab:red", "o"),
    ("reproject chain +4 extra, alpha 0.1 (default)",
     lambda r: r["accumulate"] == "reproject" and r["reproject"] == "chain" and str(r["extra_spp"]) == "4"
     and r["alpha"] == "0.1" and r["denoise"] == "off", "tab:green", "s"),
    ("... + denoise svgf",
     lambda r: r["accumulate"] == "reproject" and r["reproject"] == "chain" and str(r["extra_spp"]) == "4"
     and r["alpha"] == "0.1" and r["denoise"] == "svgf", "tab:purple", "D"),
    ("reproject chain +4 extra, alpha auto",
     lambda r: r["accumulate"] == "reproject" and r["alpha"] == "auto", "tab:olive", "^"),
    ("plain accumulation, alpha 0.1", lambda r: r["accumulate"] == "plain", "tab:blue", "v"),
    ("reproject paper, no extra", lambda r: r["accumulate"] == "reproject" and r["reproject"] == "paper",
     "tab:orange", "<"),
    ("reproject chain, no extra",
     lambda r: r["accumulate"] == "reproject" and r["reproject"] == "chain" and str(r["extra_spp"]) == "0",
     "tab:brown", ">"),
]


def _plt():
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib import ticker
        return plt, ticker
    except ImportError:
        print("matplotlib not installed: no plots")
        return None, None


def _width(panels):
    return max(9.0, 4.6 * panels)


def _log_axes(ax, ticker, axes="xy"):
    # Labels at 1, 2 and 5 of each decade, none at the minor ticks: they do not run into each other.
    for axis in [ax.xaxis] * ("x" in axes) + [ax.yaxis] * ("y" in axes):
        axis.set_major_locator(ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(ticker.FuncFormatter(lambda v, _: "%g" % v))
        axis.set_minor_formatter(ticker.NullFormatter())
    ax.grid(True, which="major", alpha=0.3)


def _time_axes(ax, ticker, title, ylabel):
    ax.set_xscale("log")
    ax.set_yscale("log")
    _log_axes(ax, ticker)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("GPU ms per frame (median of rounds; bars: min-max)", fontsize=8)
    ax.set_ylabel(ylabel, fontsize=8)


def _legend(fig, handles, ncol):
    """Below the panels, outside the data."""
    fig.legend(handles=list(handles.values()), labels=list(handles), loc="lower center", ncol=ncol, fontsize=8,
               frameon=False)


def _pareto(ax, rows, colour, marker, label, hollow=False, ls="-"):
    rs = sorted(rows, key=lambda r: int(r["spp"]))
    if not rs:
        return None
    x = np.array([r["ms"] for r in rs])
    y = np.array([r["relmse_steady"] for r in rs])
    err = np.array([[r["ms"] - r["ms_min"] for r in rs], [r["ms_max"] - r["ms"] for r in rs]])
    h = ax.errorbar(x, y, xerr=err, color=colour, marker=marker, ls=ls if len(rs) > 1 else "", ms=5, capsize=2,
                    mfc="none" if hollow else colour, label=label, lw=1.2)
    for r in rs:
        ax.annotate(str(int(r["spp"])), (r["ms"], r["relmse_steady"]), fontsize=6, xytext=(3, 3),
                    textcoords="offset points", color=colour)
    return h


def figures(a, rows, frame_rows, meta):
    plt, ticker = _plt()
    if plt is None:
        return {}
    figs = {}
    size = meta["size"]
    win, n = meta["window"], meta["frames"]
    for scene in meta["scenes"]:
        paths = meta["paths"]
        main = [r for r in rows if r["scene"] == scene and r["size"] == size]
        # Error against time, light sampling on.
        fig, axes = plt.subplots(1, len(paths), figsize=(_width(len(paths)), 4.0), squeeze=False)
        handles = {}
        for ax, path in zip(axes[0], paths):
            on = [r for r in main if r["path"] == path and r["light_sampling"] == "on"]
            for name, match, colour, marker in SERIES:
                h = _pareto(ax, [r for r in on if match(r)], colour, marker, name)
                if h is not None:
                    handles[name] = h
            _time_axes(ax, ticker, "%s, %s" % (scene, path), "relMSE, frames %d-%d" % (n - win + 1, n))
        _legend(fig, handles, 3)
        fig.suptitle("Error against run time, light sampling on (%s, %s; numbers: spp)" % (
            size, meta["device"].split(" (")[0]), fontsize=10)
        fig.tight_layout(rect=(0, 0.12, 1, 0.94))
        figs["time-" + scene] = _save(fig, a, "error-vs-time-%s.png" % scene, plt)

        # Light sampling off against on.
        off_paths = [p for p in paths if any(r["path"] == p and r["light_sampling"] == "off" for r in main)]
        if off_paths:
            fig, axes = plt.subplots(1, len(off_paths), figsize=(_width(len(off_paths)), 4.0), squeeze=False)
            handles = {}
            for ax, path in zip(axes[0], off_paths):
                for lights, colour_none, colour_rp in (("on", "tab:red", "tab:green"), ("off", "tab:gray", "tab:cyan")):
                    rs = [r for r in main if r["path"] == path and r["light_sampling"] == lights]
                    for name, match, colour, marker in SERIES[:2]:
                        c = colour_none if marker == "o" else colour_rp
                        label = "%s, light sampling %s" % (name, lights)
                        h = _pareto(ax, [r for r in rs if match(r)], c, marker, label, hollow=lights == "off",
                                    ls="-" if lights == "on" else "--")
                        if h is not None:
                            handles[label] = h
                _time_axes(ax, ticker, "%s, %s" % (scene, path), "relMSE, frames %d-%d" % (n - win + 1, n))
            _legend(fig, handles, 2)
            fig.suptitle("Light sampling off (the paper's tracer) against on (%s; numbers: spp)" % size, fontsize=10)
            fig.tight_layout(rect=(0, 0.16, 1, 0.93))
            figs["off-" + scene] = _save(fig, a, "light-off-%s.png" % scene, plt)

        # Error over the frames, 1 spp, light sampling on.
        fig, axes = plt.subplots(1, len(paths), figsize=(_width(len(paths)), 3.8), squeeze=False)
        handles = {}
        for ax, path in zip(axes[0], paths):
            fr = [r for r in frame_rows if r["scene"] == scene and r["path"] == path and r["size"] == size
                  and r["light_sampling"] == "on" and int(r["spp"]) == 1]
            for name, match, colour, marker in SERIES:
                rs = sorted((r for r in fr if match(r)), key=lambda r: int(r["frame"]))
                if not rs:
                    continue
                x, y = [], []
                for r in rs:
                    if x and int(r["frame"]) + 1 > x[-1] + 1:
                        x.append(np.nan)
                        y.append(np.nan)  # the frames between the windows are not written
                    x.append(int(r["frame"]) + 1)
                    y.append(r["relmse"])
                handles[name], = ax.semilogy(x, y, color=colour, marker=marker, ms=2.5, lw=1, label=name)
            ax.axvspan(win + 0.5, n - win + 0.5, color="0.92", lw=0)
            ax.text((n + 1) / 2, 0.5, "not written", transform=ax.get_xaxis_transform(), ha="center", fontsize=7,
                    color="0.5")
            _log_axes(ax, ticker, "y")
            ax.set_title("%s, %s, 1 spp" % (scene, path), fontsize=10)
            ax.set_xlabel("frame (from 1)", fontsize=8)
            ax.set_ylabel("relMSE", fontsize=8)
        _legend(fig, handles, 3)
        fig.suptitle("Error over the frames of each path, light sampling on (%s)" % size, fontsize=10)
        fig.tight_layout(rect=(0, 0.13, 1, 0.94))
        figs["frames-" + scene] = _save(fig, a, "error-over-frames-%s.png" % scene, plt)

    recovery = meta.get("recovery", {})
    if recovery:
        fig, ax = plt.subplots(figsize=(8.0, 4.0))
        groups = sorted({k.rsplit(" ", 1)[0] for k in recovery})
        colours = ["tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown", "tab:olive",
                   "tab:cyan"]
        for key in sorted(recovery):
            rec = recovery[key]
            group, variant = key.rsplit(" ", 1)
            ages = sorted(int(k) for k in rec if int(k) > 0)
            extra = "extra" in variant
            colour = colours[groups.index(group) % len(colours)]
            ax.semilogy(ages, [rec[str(k)] for k in ages], color=colour, marker="s" if extra else "o",
                        ls="--" if extra else "-", ms=4, label="%s, %s" % (group, variant))
            if "0" in rec and not extra:
                # What they recover to: the pixels with 10 frames of history or more.
                ax.axhline(rec["0"], color=colour, ls=":", lw=1)
        ax.set_xlabel("frames since the pixels were revealed (1: the frame they appear)", fontsize=8)
        ax.set_ylabel("relMSE of those pixels, clipped at 1 a pixel", fontsize=8)
        ax.set_xticks(range(1, max(int(k) for r in recovery.values() for k in r) + 1))
        _log_axes(ax, ticker, "y")
        ax.set_title("Recovery of revealed pixels\n(reproject, 1 spp, alpha %s, light sampling on; dashed: 4 extra "
                     "samples; dotted: pixels with 10 frames of history or more)" % meta["alpha"], fontsize=9)
        ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5), frameon=False)
        fig.tight_layout()
        figs["recovery"] = _save(fig, a, "recovery.png", plt)
    for scene in meta["scenes"]:
        for path in meta["paths"]:
            name = strip_name(scene, path)
            if os.path.exists(os.path.join(a.out, name)):
                figs[("strip", scene, path)] = name
    return figs


def strip_name(scene, path):
    return "strip-%s-%s.png" % (scene, path.replace(":", "-"))


def strips(a, images):
    """reference | none | reproject | denoise, at the steady window's last frame, 1 spp, light sampling on."""
    plt, _ = _plt()
    if plt is None:
        return
    for (scene, path), im in images.items():
        order = [k for k in ("reference", "none", "reproject", "denoise") if k in im]
        h, w = im["reference"].shape[:2]
        fig, axes = plt.subplots(1, len(order), figsize=(2.6 * len(order) * w / h * 9 / 16, 1.9), squeeze=False)
        titles = {"reference": "reference", "none": "no accumulation", "reproject": "reproject (default)",
                  "denoise": "reproject + svgf"}
        for ax, k in zip(axes[0], order):
            ax.imshow(ek.tonemap(im[k]), interpolation="nearest")
            ax.set_title(titles[k], fontsize=8)
            ax.axis("off")
        fig.suptitle("%s, %s, frame %d, 1 spp, light sampling on" % (scene, path, im["frame"] + 1), fontsize=8)
        fig.tight_layout(rect=(0, 0, 1, 0.9))
        _save(fig, a, strip_name(scene, path), plt)


def _save(fig, a, name, plt):
    path = os.path.join(a.out, name)
    fig.savefig(path + ".tmp.png", dpi=110, bbox_inches="tight")  # nothing outside the canvas is cut
    os.replace(path + ".tmp.png", path)
    plt.close(fig)
    return name
