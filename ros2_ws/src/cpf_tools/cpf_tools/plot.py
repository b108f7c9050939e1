"""Figures of a recorded run in the manner of the paper's Figs. 5-9, plus metrics.json and
summary.md, from the bag alone (rosbags + numpy + matplotlib; no rclpy needed).

    plot BAG [--out DIR] [--settle S] [--settle-after S] [--snapshots K] [--dpi D]
    (or: ros2 run cpf_tools plot BAG; scripts/plot.py BAG enters the environment first)

Writes into DIR (default: BAG/../figures):
  coordination_error.png   max_ij |gamma_i - gamma_j| (Fig. 5), linear and log scale
  path_error.png           ||p_i - p_d,i|| per UAV (Fig. 6)
  tension.png              wire tension per UAV, and the spread (max-min)/mean (Fig. 7)
  load_speed.png           |v_load| against the profile v_L(gamma) (Fig. 8)
  formation_3d.png         formation snapshots in 3-D, wires drawn (Fig. 9)
  formation_top.png        the same from above
  gamma.png                gamma_i and gamma_dot_i per UAV
  fault.png                only for a run that lost a vehicle (a hook released): the attached
                           wires' tensions, the load path error, the coordination error, and the
                           formation from above in the path-tangent frame before, during and
                           after the re-planned move
  phases.png               only for a mission from the ground and back (scenario ground:): the
                           altitudes of the UAVs and the load over the ground, the wire tensions
                           with each wire's hover share, the load's swing from the vertical of the
                           UAVs' centroid, the ground's normal force on the load, the phases as
                           shaded, labelled bands (HOLD with its reason in the title)
  wind.png                 only for a run in air (scenario wind:, any nonzero wind): the wind at
                           the load (north, east, up, speed), the drag on the load and on each
                           UAV, the load path error, the wire tensions; the cruise shaded
  rigid.png                only for a rigid-body load (scenario load.kind: rigid): its attitude
                           error against level with the mission's heading and its tilt from level,
                           its body rates, the load path error, the wire tensions; the cruise shaded
  metrics.json, summary.md (with the fault metrics, metrics.json 'fault', after a loss; with the
                           ground metrics and targets, metrics.json 'ground', for a ground mission)
Plots use east/north/up axes (up = -z_ned). Progress lines go to stderr.
"""
import argparse
import json
import sys
from pathlib import Path

from cpf_tools import bagmetrics, targets
from cpf_tools.metrics_rigid import has_rigid
from cpf_tools.metrics_wind import has_wind
# the text of summary.md is cpf_tools.run_summary's; its writers stay importable from here
from cpf_tools.run_summary import fault_summary_lines, fmt as _fmt, ground_summary_lines, summary_markdown

__all__ = ['COLORS', 'PHASE_COLORS', 'fault_instants', 'fault_summary_lines', 'fig_coordination', 'fig_fault',
           'fig_formation', 'fig_gamma', 'fig_path_error', 'fig_phases', 'fig_speed', 'fig_tension',
           'fig_rigid', 'fig_wind', 'ground_summary_lines', 'has_rigid', 'has_wind', 'log', 'main', 'summary_markdown']

COLORS = ['tab:blue', 'tab:orange', 'tab:green', 'tab:red', 'tab:purple', 'tab:brown',
          'tab:pink', 'tab:gray', 'tab:olive', 'tab:cyan']


def log(msg):
    print(f'[plot] {msg}', file=sys.stderr, flush=True)


def _color(k):
    return COLORS[k % len(COLORS)]


def _mark_events(ax, data, metrics):
    """Vertical lines at t_settle, at graph swaps and at the losses of vehicles."""
    ax.axvline(metrics['t_settle'], color='0.6', lw=0.8, ls=':')
    for g in data['graphs'][1:]:
        ax.axvline(g['t_recv'], color='tab:red', lw=0.8, ls='--')
        ax.text(g['t_recv'], 1.0, f" graph: {g['name']}", transform=ax.get_xaxis_transform(),
                va='top', ha='left', fontsize=7, color='tab:red')
    _mark_losses(ax, metrics)


def _mark_losses(ax, metrics, label=False):
    """A vertical line at each loss (a hook released), with the UAV's id."""
    first = True
    for x in (metrics.get('fault') or {}).get('losses', []):
        ax.axvline(x['t'], color='tab:purple', lw=1.0, ls='-.',
                   label='loss (hook released)' if label and first else None)
        ax.text(x['t'], 0.98, f" UAV {x['uav']} lost ({x['kind']})", transform=ax.get_xaxis_transform(),
                va='top', ha='left', fontsize=7, color='tab:purple')
        first = False


def _shade_transitions(ax, metrics, label=False):
    """Shading over each move to a re-planned formation (as the survivors' statuses report it;
    [t_loss, t_loss + transition_time] when they do not)."""
    f = metrics.get('fault') or {}
    spans = f.get('transition_observed') or f.get('transition_windows') or []
    for k, (a, b) in enumerate(spans):
        ax.axvspan(a, b, color='#e6dcf5', lw=0, zorder=0, label='re-planned move' if label and k == 0 else None)


def _shade_phases(ax, metrics):
    s = metrics['series']
    t = s['t']
    for mask, color, label in ((s['accel'], '#fde7c8', 'accel./decel.'), (s['cruise'], '#d9f0d9', 'cruise (trimmed)')):
        first = True
        for a, b in bagmetrics._segments(mask):
            ax.axvspan(t[a], t[b - 1], color=color, lw=0, zorder=0, label=label if first else None)
            first = False


def _fig_linear_and_log(plt, data, m, out, curves, bound_key, bound_label, ylabel, title):
    """An error on a linear (top) and a log scale (bottom), with its issue-6 bound and the events.
    curves: [(t, values, color, label or None)]; an unlabelled curve is drawn a little thicker."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for t, e, color, label in curves:
        a1.plot(t, e, color=color, lw=1.2 if label is None else 1.0, label=label)
        pos = e > 0
        a2.semilogy(t[pos], e[pos], color=color, lw=1.2 if label is None else 1.0)
    a2.axhline(bagmetrics.ACCEPTANCE[bound_key][1], color='k', lw=0.8, ls='--', label=bound_label)
    for ax in (a1, a2):
        _mark_events(ax, data, m)
        ax.grid(True, alpha=0.3)
    a1.set_ylabel(ylabel)
    a2.set_ylabel('log scale [m]')
    a2.set_xlabel('t [s]')
    if any(label is not None for *_, label in curves):
        a1.legend(loc='upper right', fontsize=8)
    a2.legend(loc='upper right', fontsize=8)
    a1.set_title(f"{title} (max after t = {m['t_settle']:g} s: {_fmt(m[bound_key])} m)")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def fig_coordination(plt, data, m, out):
    s = m['series']
    t, e = s['t_coord'], s['coordination_error']
    curves = [(t, e, 'tab:blue', None)] if e.size else []
    _fig_linear_and_log(plt, data, m, out, curves, 'coordination_error_max', '0.01 m bound',
                        r'max$_{ij}|\gamma_i-\gamma_j|$ [m]', 'Coordination error')


def fig_path_error(plt, data, m, out):
    curves = [(s['t'], s['path_error'], _color(k), f'UAV {i}')
              for k, (i, s) in enumerate(sorted(data['status'].items()))]
    _fig_linear_and_log(plt, data, m, out, curves, 'path_error_max', '0.05 m bound',
                        r'$\|p_i - p_{d,i}\|$ [m]', 'Path-following error')


def fig_tension(plt, data, m, out):
    t = data['t']
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True, gridspec_kw={'height_ratios': [2, 1]})
    _shade_phases(a1, m)
    tension = bagmetrics.attached_tension(data)   # a released wire (tension 0) is not drawn
    for k, i in enumerate(data['ids']):
        a1.plot(t, tension[:, k], color=_color(k), lw=1.0, label=f'UAV {i}')
    a1.set_ylabel('wire tension [N]')
    a1.legend(loc='upper right', fontsize=8, ncol=2)
    # zoom on the steady part: the start-up transient would flatten everything else
    steady = tension[t >= m['t_settle']]
    steady = steady[steady == steady]
    if steady.size:
        lo, hi = float(steady.min()), float(steady.max())
        pad = max(0.05 * (hi - lo), 0.02 * max(abs(hi), 1e-3))
        a1.set_ylim(lo - pad, hi + pad)
    _shade_phases(a2, m)
    sp = m['series']['tension_spread'] * 100.0
    a2.plot(t, sp, color='k', lw=1.0)
    a2.axhline(2.0, color='tab:green', lw=0.8, ls='--')
    a2.axhline(5.0, color='tab:orange', lw=0.8, ls='--')
    finite = sp[(t >= m['t_settle']) & (sp == sp)]
    if finite.size:
        a2.set_ylim(0, max(6.0, 1.1 * float(finite.max())))
    a2.set_ylabel('spread [%]')
    a2.set_xlabel('t [s]')
    for ax in (a1, a2):
        _mark_events(ax, data, m)
        ax.grid(True, alpha=0.3)
    a1.set_title(f"Wire tensions (spread: cruise {_fmt(m['tension_spread_cruise_max'], '.3%')}, "
                 f"accel./decel. {_fmt(m['tension_spread_accel_max'], '.3%')})")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def fig_speed(plt, data, m, out):
    s = m['series']
    fig, ax = plt.subplots(figsize=(7, 4))
    _shade_phases(ax, m)
    ax.plot(s['t'], s['load_speed'], color='tab:blue', lw=1.2, label=r'load speed $\|v_L\|$')
    ax.plot(s['t'], s['load_speed_profile'], color='k', lw=1.0, ls='--', label=r'profile $v_L(\gamma)$')
    _mark_events(ax, data, m)
    ax.set_xlabel('t [s]')
    ax.set_ylabel('speed [m/s]')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='lower center', fontsize=8)
    ax.set_title(f"Load speed (cruise: {_fmt(m['load_speed_cruise_min'], '.4g')} .. "
                 f"{_fmt(m['load_speed_cruise_max'], '.4g')} m/s)")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def fig_gamma(plt, data, m, out):
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for k, (i, g) in enumerate(sorted(data['gamma'].items())):
        a1.plot(g['t'], g['gamma'], color=_color(k), lw=1.0, label=f'UAV {i}')
        a2.plot(g['t'], g['gamma_dot'], color=_color(k), lw=1.0)
    a1.set_ylabel(r'$\gamma_i$ [m]')
    a2.set_ylabel(r'$\dot\gamma_i$ [m/s]')
    a2.set_xlabel('t [s]')
    for ax in (a1, a2):
        _mark_events(ax, data, m)
        ax.grid(True, alpha=0.3)
    a1.legend(loc='upper left', fontsize=8)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def _enu(p):
    """ned (..., 3) -> east, north, up."""
    return p[..., 1], p[..., 0], -p[..., 2]


def _snapshot_indices(t, k):
    if len(t) == 0:
        return []
    times = [t[0] + (t[-1] - t[0]) * j / max(k - 1, 1) for j in range(k)]
    return sorted({int(min(len(t) - 1, max(0, t.searchsorted(x)))) for x in times})


def _reference_path(data):
    import numpy as np
    mi = data.get('mission')
    if not mi:
        return None
    p = mi['path']
    o = np.array(p['origin'], dtype=float)
    if mi['path_kind'] == 0 and p['radius'] > 0:  # circle
        a = np.linspace(0, 2 * np.pi, 361)
        return np.column_stack([o[0] + p['radius'] * np.cos(a), o[1] + p['radius'] * np.sin(a), np.full_like(a, o[2])])
    if mi['path_kind'] == 3 and p['waypoints']:
        return np.array(p['waypoints'], dtype=float)
    return None


def _attached(data, j, k):
    """The wire of UAV index k holds the load at state j (a released hook draws no wire)."""
    att = data.get('attached')
    return True if att is None else bool(att[j, k])


def fig_formation(plt, data, m, out3d, outtop, k_snap):
    import numpy as np
    t = data['t']
    idx = _snapshot_indices(t, k_snap)
    P, L = data['uav_pos'], data['load_pos']
    ref = _reference_path(data)

    fig = plt.figure(figsize=(8, 6.5))
    ax = fig.add_subplot(111, projection='3d')
    if ref is not None:
        e, n, u = _enu(ref)
        ax.plot(e, n, u, color='0.7', lw=0.8, ls='--', label='load path')
    e, n, u = _enu(L)
    ax.plot(e, n, u, color='k', lw=0.6, alpha=0.6, label='load')
    for k, i in enumerate(data['ids']):
        e, n, u = _enu(P[:, k])
        ax.plot(e, n, u, color=_color(k), lw=0.5, alpha=0.5, label=f'UAV {i}')
    for j in idx:
        le, ln, lu = _enu(L[j])
        ax.scatter([le], [ln], [lu], color='k', s=12, depthshade=False)
        for k in range(data['n_uavs']):
            pe, pn, pu = _enu(P[j, k])
            if _attached(data, j, k):
                ax.plot([pe, le], [pn, ln], [pu, lu], color='0.3', lw=0.8)
            ax.scatter([pe], [pn], [pu], color=_color(k), s=18, depthshade=False)
        ax.text(le, ln, lu - 0.6, f't={t[j]:.0f}s', fontsize=7, ha='center')
    ax.set_xlabel('east [m]')
    ax.set_ylabel('north [m]')
    ax.set_zlabel('up [m]')
    from matplotlib.ticker import MaxNLocator
    ax.zaxis.set_major_locator(MaxNLocator(4))
    allp = np.concatenate([P.reshape(-1, 3), L])
    e, n, u = _enu(allp)
    span = max(np.ptp(e), np.ptp(n), 1.0) / 2
    ce, cn = (e.max() + e.min()) / 2, (n.max() + n.min()) / 2
    ax.set_xlim(ce - span, ce + span)
    ax.set_ylim(cn - span, cn + span)
    try:
        ax.set_box_aspect((1, 1, max(0.35, min(1.0, np.ptp(u) / (2 * span)))))
    except AttributeError:  # pragma: no cover (old matplotlib)
        pass
    ax.legend(loc='upper left', fontsize=7)
    ax.set_title('Formation snapshots (wires drawn)')
    fig.tight_layout()
    fig.savefig(out3d)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    if ref is not None:
        e, n, _ = _enu(ref)
        ax.plot(e, n, color='0.7', lw=0.8, ls='--', label='load path')
    e, n, _ = _enu(L)
    ax.plot(e, n, color='k', lw=0.6, alpha=0.6, label='load')
    for k, i in enumerate(data['ids']):
        e, n, _ = _enu(P[:, k])
        ax.plot(e, n, color=_color(k), lw=0.5, alpha=0.5, label=f'UAV {i}')
    for j in idx:
        le, ln, _ = _enu(L[j])
        ax.plot([le], [ln], 'ko', ms=3)
        for k in range(data['n_uavs']):
            pe, pn, _ = _enu(P[j, k])
            if _attached(data, j, k):
                ax.plot([pe, le], [pn, ln], color='0.3', lw=0.8)
            ax.plot([pe], [pn], 'o', color=_color(k), ms=4)
        ax.annotate(f't={t[j]:.0f}s', (le, ln), fontsize=7, xytext=(3, 3), textcoords='offset points')
    ax.set_aspect('equal', adjustable='datalim')
    ax.set_xlabel('east [m]')
    ax.set_ylabel('north [m]')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='upper right', fontsize=7)
    ax.set_title('Formation snapshots, top view')
    fig.tight_layout()
    fig.savefig(outtop)
    plt.close(fig)


def _tangent_frame(data, j, path=None, gamma=None):
    """(R, psi): R (2, 2) maps a horizontal ned offset to the path-tangent frame at state j
    (x along the track heading psi = direction of the load's horizontal velocity, y to its right);
    at rest, psi is the load path's tangent at the load gamma."""
    import math
    import numpy as np
    vx, vy = float(data['load_vel'][j, 0]), float(data['load_vel'][j, 1])
    if math.hypot(vx, vy) > 1e-3 or path is None or gamma is None or gamma != gamma:
        psi = math.atan2(vy, vx)
    else:
        psi = path.tangent_angle(float(gamma))
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, s], [-s, c]]), psi


def fault_instants(data, m):
    """[(label, state index)] of the formation panel: 1 s before the first loss, the middle of the
    re-planned move, and settle_after after the last loss (or the end of the run)."""
    import numpy as np
    f = m['fault']
    t = data['t']
    t_first, t_last = f['losses'][0]['t'], f['losses'][-1]['t']
    t_mid = 0.5 * (t_first + t_last + f['transition_time'])
    t_after = t_last + f['settle_after']
    out = []
    for label, x in ((f'{t_first - 1.0:.1f} s: 1 s before the loss', t_first - 1.0),
                     (f'{t_mid:.1f} s: mid-move', t_mid),
                     (f'{min(t_after, float(t[-1])):.1f} s: ' + ('loss + %g s' % f['settle_after']
                                                                if t_after <= t[-1] else 'end'), t_after)):
        j = int(min(len(t) - 1, max(0, np.searchsorted(t, x))))
        out.append((label, j))
    return out


def fig_fault(plt, data, m, out):
    """The run that lost a vehicle: (a) attached wire tensions, (b) load path error, (c) coordination
    error, (d) the formation from above in the path-tangent frame at three instants."""
    import numpy as np
    f = m['fault']
    t = data['t']
    fig, axs = plt.subplots(2, 2, figsize=(13, 8.5))
    (a1, a2), (a3, a4) = axs
    # (a) tensions of the attached wires
    T = bagmetrics.attached_tension(data)
    for k, i in enumerate(data['ids']):
        a1.plot(t, T[:, k], color=_color(k), lw=1.0, label=f'UAV {i}' + (' (lost)' if int(i) in f['lost'] else ''))
    steady = T[t >= m['t_settle']]
    steady = steady[steady == steady]
    if steady.size:
        lo, hi = float(steady.min()), float(steady.max())
        pad = max(0.05 * (hi - lo), 0.02 * max(abs(hi), 1e-3))
        a1.set_ylim(lo - pad, hi + pad)
    a1.set_ylabel('wire tension [N]')
    a1.set_title(f"(a) attached wires: peak {_fmt(f['tension_peak_transition'], '.3g')} N in the move, "
                 f"share after {_fmt(f['tension_share_after'], '.3g')} N", fontsize=9)
    a1.legend(loc='lower left', fontsize=7, ncol=2)
    # (b) load path error
    e = f['series']['load_path_error']
    pos = e > 0
    a2.semilogy(t[pos], e[pos], color='k', lw=1.0)
    a2.set_ylabel(r'load path error $\|p_L - p_L(\gamma_L)\|$ [m]')
    a2.set_title(f"(b) load path error: before {_fmt(f['load_path_error_before'])} m, peak "
                 f"{_fmt(f['load_path_error_peak'])} m, after {_fmt(f['load_path_error_after'])} m", fontsize=9)
    # (c) coordination error
    s = m['series']
    tc, ec = s['t_coord'], s['coordination_error']
    pos = ec > 0
    a3.semilogy(tc[pos], ec[pos], color='tab:blue', lw=1.0)
    a3.axhline(bagmetrics.ACCEPTANCE['coordination_error_max'][1], color='k', lw=0.8, ls='--', label='0.01 m bound')
    a3.set_ylabel(r'max$_{ij}|\gamma_i-\gamma_j|$, team [m]')
    a3.set_title(f"(c) coordination error: peak {_fmt(f['coordination_error_peak'])} m, after "
                 f"{_fmt(f['coordination_error_after'])} m", fontsize=9)
    for k, ax in enumerate((a1, a2, a3)):
        _shade_transitions(ax, m, label=(k == 2))
        _mark_losses(ax, m, label=(k == 2))
        ax.axvline(m['t_settle'], color='0.6', lw=0.8, ls=':')
        ax.set_xlabel('t [s]')
        ax.grid(True, alpha=0.3)
    a3.legend(loc='center right', fontsize=7)
    # (d) the formation from above, path-tangent frame
    P, L = data['uav_pos'], data['load_pos']
    path = bagmetrics.load_path(data.get('mission'))
    lg = s['load_gamma']
    lost = set(f['lost'])
    markers = ['o', 's', '^']
    styles = [':', '--', '-']
    frame = []
    for n, (label, j) in enumerate(fault_instants(data, m)):
        R, _ = _tangent_frame(data, j, path, lg[j])
        rel = (P[j, :, :2] - L[j, :2]) @ R.T            # (N, 2): x along the track, y to its right
        keep = [k for k in range(data['n_uavs']) if _attached(data, j, k)]
        if keep:
            ring = sorted(keep, key=lambda k: np.arctan2(rel[k, 1], rel[k, 0]))
            ring.append(ring[0])
            a4.plot(rel[ring, 1], rel[ring, 0], color='0.4', lw=0.8, ls=styles[n], marker=markers[n], ms=9,
                    mfc='none', mec='0.4', label=label)
            frame.extend(rel[keep])
        for k, i in enumerate(data['ids']):
            if _attached(data, j, k):
                a4.plot(rel[k, 1], rel[k, 0], marker=markers[n], color=_color(k), ms=6, ls='none')
                if n == 0:
                    a4.annotate(f'{i}', (rel[k, 1], rel[k, 0]), fontsize=7, xytext=(4, 4), textcoords='offset points')
            elif int(i) in lost:  # released: flies clear of the team (outside the frame, mostly)
                a4.plot(rel[k, 1], rel[k, 0], marker='x', color='0.5', ms=7, mew=1.5, ls='none')
            if n == 0 and int(i) in lost:
                t_lost = next(x['t'] for x in f['losses'] if x['uav'] == int(i))
                a4.plot(rel[k, 1], rel[k, 0], marker='x', color='tab:red', ms=12, mew=2.0, ls='none',
                        label=f'UAV {i} (lost at {t_lost:g} s)')
                frame.append(rel[k])
    a4.plot(0, 0, marker='+', color='k', ms=10, mew=1.5, ls='none', label='load')
    if frame:
        fr = np.array(frame)
        half = max(float(np.max(np.abs(fr))) + 1.0, 1.0)
        a4.set_xlim(-half, half)
        a4.set_ylim(-half, half)
    a4.set_aspect('equal', adjustable='box')
    a4.set_xlabel('y, right of the track [m]')
    a4.set_ylabel('x, along the track heading [m]')
    a4.grid(True, alpha=0.3)
    a4.legend(loc='upper left', bbox_to_anchor=(1.02, 1.0), fontsize=7, borderaxespad=0.0)
    a4.set_title('(d) formation from above, relative to the load (path-tangent frame)', fontsize=9)
    who = ', '.join(f"UAV {x['uav']} at {x['t']:g} s ({x['kind']})" for x in f['losses'])
    fig.suptitle(f"Losing a vehicle: {who}; {f['survivors']} survivors, re-planned move over "
                 f"{f['transition_time']:g} s", fontsize=11)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


# the phases' bands (AgentStatus.PHASE_*: TAKEOFF .. HOLD)
PHASE_COLORS = {1: '#e8eef7', 2: '#fdf0d5', 3: '#fde2cf', 4: '#dff0df', 5: '#e6dcf5', 6: '#f5dcea', 7: '#dcecf5',
                8: '#eeeeee', 9: '#f7c6c6'}


def _shade_phase_bands(ax, timeline, t_end, labels=True):
    """Each phase of the timeline [(t_start, phase, reason)] as a shaded band to the next one's start
    (the last to t_end), labelled at the top of the axes with its name."""
    for k, (t0, p, _) in enumerate(timeline):
        t1 = timeline[k + 1][0] if k + 1 < len(timeline) else t_end
        if t1 <= t0:
            continue
        ax.axvspan(t0, t1, color=PHASE_COLORS.get(p, '#eeeeee'), lw=0, zorder=0)
        ax.axvline(t0, color='0.55', lw=0.6, ls=':', zorder=1)
        if labels:
            ax.text(0.5 * (t0 + t1), 0.98, bagmetrics.phase_name(p), transform=ax.get_xaxis_transform(),
                    ha='center', va='top', fontsize=6.5, rotation=90 if t1 - t0 < 0.06 * max(t_end, 1e-9) else 0,
                    color='0.25', zorder=5)


def fig_phases(plt, data, m, out):
    """A mission from the ground and back, over time: (a) the altitudes (-z) of every UAV and of the
    load, with the ground; (b) the wire tensions, each wire's hover share dashed; (c) the load's
    swing from the vertical of the UAVs' centroid [deg]; (d) the ground's normal force on the load;
    the phases as shaded, labelled bands on every panel."""
    import numpy as np
    g = m['ground']
    t = data['t']
    tl = g['phases']
    t_end = float(t[-1]) if len(t) else 0.0
    fig, axs = plt.subplots(4, 1, figsize=(12, 10), sharex=True,
                            gridspec_kw={'height_ratios': [2.2, 2.0, 1.3, 1.3]})
    a1, a2, a3, a4 = axs
    mi = data.get('mission') or {}
    ground_up = float(mi.get('ground_height', 0.0))
    for k, i in enumerate(data['ids']):
        a1.plot(t, -data['uav_pos'][:, k, 2], color=_color(k), lw=1.0, label=f'UAV {i}')
    a1.plot(t, -data['load_pos'][:, 2], color='k', lw=1.4, label='load')
    a1.axhline(ground_up, color='saddlebrown', lw=1.2, label='ground')
    a1.set_ylabel('altitude -z [m]')
    a1.legend(loc='center left', bbox_to_anchor=(1.005, 0.5), fontsize=7)
    T = bagmetrics.attached_tension(data)
    share = g.get('hover_share') or {}
    for k, i in enumerate(data['ids']):
        a2.plot(t, T[:, k], color=_color(k), lw=1.0, label=f'UAV {i}')
        sh = share.get(int(i), share.get(str(int(i))))
        if sh is not None and sh == sh:
            a2.axhline(sh, color=_color(k), lw=0.9, ls='--')
    finite = [v for v in share.values() if v is not None and v == v]
    if finite:
        a2.axhline(1.3 * max(finite), color='tab:red', lw=0.8, ls=':', label='1.3 x hover share')
    a2.set_ylabel('wire tension [N]')
    a2.legend(loc='center left', bbox_to_anchor=(1.005, 0.5), fontsize=7)
    a2.set_title(f"(b) wire tensions, hover shares dashed: snatch {_fmt(g.get('snatch_ratio'), '.3f')} x share",
                 fontsize=9)
    sw = g['series']['swing_deg']
    a3.plot(t, sw, color='tab:purple', lw=1.0)
    a3.axhline(5.0, color='k', lw=0.8, ls='--', label='5 deg (LIFT)')
    ph = g['series']['phase']
    lift = ph == bagmetrics.PHASE_LIFT
    # the scale of the phases in which the wires carry the load (the swing means nothing once the
    # UAVs land beside it)
    carried = (ph >= bagmetrics.PHASE_PRETENSION) & (ph <= bagmetrics.PHASE_LOWER)
    fin = sw[carried & np.isfinite(sw)]
    if fin.size:
        a3.set_ylim(0.0, max(6.0, min(float(fin.max()) * 1.1, 90.0)))
    a3.set_ylabel('swing [deg]')
    a3.legend(loc='center left', bbox_to_anchor=(1.005, 0.5), fontsize=7)
    a3.set_title(f"(c) swing of the load from the vertical of the UAVs' centroid: max in LIFT "
                 f"{_fmt(g.get('lift_swing_max_deg'), '.2f')} deg" + ('' if lift.any() else ' (no LIFT)'), fontsize=9)
    nf = data.get('load_normal_force')
    if nf is not None:
        a4.plot(t, nf, color='saddlebrown', lw=1.0, label='normal force on the load')
    ml, gr = float(mi.get('load_mass', 0.0) or 0.0), float(mi.get('gravity', 9.81) or 9.81)
    if ml > 0:
        a4.axhline(ml * gr, color='k', lw=0.8, ls='--', label='load weight')
    a4.set_ylabel('normal force [N]')
    a4.set_xlabel('t [s]')
    a4.legend(loc='center left', bbox_to_anchor=(1.005, 0.5), fontsize=7)
    a4.set_title(f"(d) ground on the load: lift-off at {_fmt(g.get('liftoff_time'), '.2f')} s (drag "
                 f"{_fmt(g.get('liftoff_drag'))} m), touchdown at {_fmt(g.get('touchdown_time'), '.2f')} s, "
                 f"{_fmt(g.get('touchdown_speed'))} m/s, {_fmt(g.get('set_down_error'))} m from the set-down point",
                 fontsize=9)
    a1.set_title(f"(a) altitudes: the UAVs land at {_fmt(g.get('uav_landing_speed_max'))} m/s (max)", fontsize=9)
    for ax in axs:
        _shade_phase_bands(ax, tl, t_end)
        ax.grid(True, alpha=0.3)
        ax.set_xlim(float(t[0]) if len(t) else 0.0, t_end)
    title = f"From the ground and back: {m.get('mission') or 'mission'}, {data['n_uavs']} UAVs, final phase " \
            f"{g['final_phase']}"
    if g.get('hold_reason'):
        title += f"\nHOLD: {g['hold_reason']}"
    if not g.get('agents_agree', True):
        title += f"\nthe agents disagree on the phases: {g.get('disagreement', '')}"
    fig.suptitle(title, fontsize=11, color='tab:red' if g.get('hold_reason') else 'k')
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def _tensions_and_cruise(data, m, axs, cruise, title):
    """The last panel of axs: each attached wire's tension, titled ``title``; on every panel the
    cruise shaded, the losses marked, a grid and a legend; the time axis the run's."""
    t = data['t']
    T = bagmetrics.attached_tension(data)
    last = axs[-1]
    for k, i in enumerate(data['ids']):
        last.plot(t, T[:, k], color=_color(k), lw=1.0, label=f'UAV {i}')
    last.set_ylabel('wire tension [N]')
    last.set_xlabel('t [s]')
    last.set_title(title, fontsize=9)
    for ax in axs:
        for j, (a, b) in enumerate(bagmetrics._segments(cruise)):
            ax.axvspan(t[a], t[b - 1], color='#d9f0d9', lw=0, zorder=0, label='cruise (trimmed)' if j == 0 else None)
        _mark_losses(ax, m)
        ax.grid(True, alpha=0.3)
        ax.legend(loc='center left', bbox_to_anchor=(1.005, 0.5), fontsize=7)
    if len(t):
        last.set_xlim(float(t[0]), float(t[-1]))


def fig_wind(plt, data, m, out):
    """A run in wind, over time: (a) the wind at the load, north, east, up and its speed; (b) the
    drag magnitude on the load and on each UAV; (c) the load path error ||p_L - p_L(gamma_bar)||
    (metrics_wind.load_error); (d) the wire tensions; the cruise shaded on every panel."""
    import numpy as np
    from cpf_tools import metrics_wind
    from cpf_tools.series import phase_masks
    t = data['t']
    w = metrics_wind.wind_metrics(data)
    cruise = phase_masks(data)['cruise']
    fig, axs = plt.subplots(4, 1, figsize=(11, 10), sharex=True)
    a1, a2, a3 = axs[:3]
    e, n, u = _enu(np.asarray(data['load_wind'], dtype=float))
    a1.plot(t, n, color='tab:blue', lw=0.9, label='north')
    a1.plot(t, e, color='tab:orange', lw=0.9, label='east')
    a1.plot(t, u, color='tab:green', lw=0.9, label='up')
    a1.plot(t, np.sqrt(e ** 2 + n ** 2 + u ** 2), color='k', lw=1.3, label='speed')
    a1.set_ylabel('wind at the load [m/s]')
    a1.set_title(f"(a) the wind at the load: rms speed in cruise {_fmt(w['load_wind_rms'], '.3g')} m/s", fontsize=9)
    a2.plot(t, np.linalg.norm(data['load_drag'], axis=-1), color='k', lw=1.3, label='load')
    ud = np.linalg.norm(data['uav_drag'], axis=-1)
    for k, i in enumerate(data['ids']):
        a2.plot(t, ud[:, k], color=_color(k), lw=0.9, label=f'UAV {i}')
    a2.set_ylabel('drag [N]')
    a2.set_title(f"(b) drag magnitude: max {_fmt(w['load_drag_max'], '.3g')} N on the load, "
                 f"{_fmt(w['uav_drag_max'], '.3g')} N on a UAV", fontsize=9)
    a3.plot(t, metrics_wind.load_error(data), color='tab:purple', lw=1.0, label='load path error')
    a3.set_ylabel('load path error [m]')
    a3.set_title(r"(c) load path error $\|p_L - p_L(\bar\gamma)\|$: cruise rms "
                 f"{_fmt(w['load_error_rmse'])} m, max {_fmt(w['load_error_max'])} m", fontsize=9)
    _tensions_and_cruise(data, m, axs, cruise, f"(d) wire tensions: spread in cruise mean "
                         f"{_fmt(w['tension_spread_mean'], '.2%')}, max {_fmt(w['tension_spread_max'], '.2%')}")
    fig.suptitle(f"In wind: {m.get('mission') or 'mission'}, {data['n_uavs']} UAVs (wind components: up = -z_ned)",
                 fontsize=11)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def fig_rigid(plt, data, m, out):
    """A run with a rigid-body load, over time: (a) its attitude error against level with the
    mission's heading and its tilt from level [deg] (metrics_rigid); (b) its body rates [rad/s];
    (c) the load path error ||p_L - p_L(gamma_bar)||; (d) the wire tensions; the cruise shaded."""
    import numpy as np
    from cpf_tools import metrics_rigid
    from cpf_tools.series import load_path_error, phase_masks
    t = data['t']
    r = m.get('rigid') or metrics_rigid.rigid_metrics(data)
    att, tilt = metrics_rigid.load_attitude_errors(data)
    cruise = phase_masks(data)['cruise']
    fig, axs = plt.subplots(4, 1, figsize=(11, 10), sharex=True)
    a1, a2, a3 = axs[:3]
    a1.plot(t, att, color='k', lw=1.2, label='attitude error')
    a1.plot(t, tilt, color='tab:red', lw=0.9, label='tilt from level')
    a1.set_ylabel('[deg]')
    a1.set_title(f"(a) the load's attitude against level with its heading: cruise rms "
                 f"{_fmt(r.get('attitude_error_rms_deg'), '.3g')} deg, max {_fmt(r.get('attitude_error_max_deg'), '.3g')} deg; "
                 f"tilt rms {_fmt(r.get('tilt_rms_deg'), '.3g')} deg", fontsize=9)
    w = np.asarray(data['load_rate'], dtype=float)
    for j, (name, color) in enumerate((('roll rate', 'tab:blue'), ('pitch rate', 'tab:orange'), ('yaw rate', 'tab:green'))):
        a2.plot(t, w[:, j], color=color, lw=0.9, label=name)
    a2.set_ylabel('body rates [rad/s]')
    a2.set_title('(b) the load\'s body rates (FRD)', fontsize=9)
    err = load_path_error(data)
    a3.plot(t, err, color='tab:purple', lw=1.0, label='load path error')
    a3.set_ylabel('load path error [m]')
    ce = err[cruise & np.isfinite(err)]
    a3.set_title(r"(c) load path error $\|p_L - p_L(\bar\gamma)\|$: cruise rms "
                 f"{_fmt(float(np.sqrt(np.mean(ce ** 2))) if ce.size else None)} m", fontsize=9)
    _tensions_and_cruise(data, m, axs, cruise, '(d) wire tensions')
    fig.suptitle(f"A rigid load: {m.get('mission') or 'mission'}, {data['n_uavs']} UAVs", fontsize=11)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(prog='plot', description=__doc__.split('\n\n')[0],
                                 epilog=__doc__.split('\n\n', 2)[2], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('bag', help='rosbag2 directory')
    ap.add_argument('--out', metavar='DIR', help='output directory (default: BAG/../figures)')
    ap.add_argument('--settle', type=float, default=targets.T_SETTLE, metavar='S', help='t_settle [s] for the metrics (default %(default)g)')
    ap.add_argument('--settle-after', type=float, default=targets.SETTLE_AFTER_LOSS, metavar='S',
                    help='after a loss: the fault metrics "after" count from the last loss + S [s] (default %(default)g)')
    ap.add_argument('--snapshots', type=int, default=6, metavar='K', help='formation snapshots (default 6)')
    ap.add_argument('--dpi', type=int, default=110, help='PNG resolution (default 110)')
    a = ap.parse_args(argv)
    if a.snapshots < 1 or a.dpi < 20:
        ap.error('--snapshots must be >= 1 and --dpi >= 20')
    bag = Path(a.bag)
    out = Path(a.out) if a.out else bag.resolve().parent / 'figures'

    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    plt.rcParams['savefig.dpi'] = a.dpi

    log(f'reading {bag}')
    try:
        data = bagmetrics.load_bag(bag)
    except bagmetrics.BagError as exc:
        log(f'ERROR: {exc}')
        return 2
    log(f"{len(data['t'])} states, {data['n_uavs']} UAVs, t = {data['t'][0]:.2f} .. {data['t'][-1]:.2f} s")
    m = bagmetrics.compute_metrics(data, t_settle=a.settle, settle_after=a.settle_after)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [
        ('coordination_error.png', lambda p: fig_coordination(plt, data, m, p)),
        ('path_error.png', lambda p: fig_path_error(plt, data, m, p)),
        ('tension.png', lambda p: fig_tension(plt, data, m, p)),
        ('load_speed.png', lambda p: fig_speed(plt, data, m, p)),
        ('gamma.png', lambda p: fig_gamma(plt, data, m, p)),
    ]
    if m.get('fault'):  # only a run that lost a vehicle
        jobs.append(('fault.png', lambda p: fig_fault(plt, data, m, p)))
    if m.get('ground'):  # only a mission from the ground and back
        jobs.append(('phases.png', lambda p: fig_phases(plt, data, m, p)))
    if has_wind(data):  # only a run in air (scenario wind:)
        jobs.append(('wind.png', lambda p: fig_wind(plt, data, m, p)))
    if has_rigid(data):  # only a rigid-body load
        jobs.append(('rigid.png', lambda p: fig_rigid(plt, data, m, p)))
    for name, fn in jobs:
        fn(out / name)
        log(f'wrote {out / name}')
    fig_formation(plt, data, m, out / 'formation_3d.png', out / 'formation_top.png', a.snapshots)
    log(f"wrote {out / 'formation_3d.png'}, {out / 'formation_top.png'}")
    (out / 'metrics.json').write_text(json.dumps(bagmetrics.to_jsonable(m), indent=2, ensure_ascii=False) + '\n',
                                      encoding='utf-8')
    (out / 'summary.md').write_text(summary_markdown(bagmetrics.to_jsonable(m), bag), encoding='utf-8')
    log(f"wrote {out / 'metrics.json'}, {out / 'summary.md'}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
