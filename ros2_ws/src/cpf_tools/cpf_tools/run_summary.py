"""summary.md of a run: its metrics against the paper's targets (targets.PAPER), the γ message
rates and graphs, and the sections of a run that lost a vehicle and of a mission from the ground
and back (pure module; cpf_tools.plot writes the file, next to metrics.json and the figures).

    text = summary_markdown(bagmetrics.to_jsonable(m), bag)   # m: bagmetrics.compute_metrics(data)
"""
from cpf_tools import bagmetrics, targets


def fmt(v, spec='.3g'):
    """v formatted with spec; 'n/a' for None or NaN."""
    if v is None or v != v:
        return 'n/a'
    return format(v, spec)


def summary_markdown(m, bag):
    """The text of summary.md (m: the jsonable metrics of compute_metrics; bag: its path, as named
    in the text); the bounds and their verdicts are targets.PAPER's (targets.rows)."""
    rows = [
        ('coordination error max\\|γi−γj\\| after t_settle [m]', 'coordination_error_max', '.3g'),
        ('path-following error max after t_settle [m]', 'path_error_max', '.3g'),
        ('load speed in cruise min [m/s]', 'load_speed_cruise_min', '.4f'),
        ('load speed in cruise max [m/s]', 'load_speed_cruise_max', '.4f'),
        ('load speed in cruise mean [m/s]', 'load_speed_cruise_mean', '.4f'),
        ('tension spread in cruise (max−min)/mean', 'tension_spread_cruise_max', '.3%'),
        ('tension spread in accel./decel. after t_settle', 'tension_spread_accel_max', '.3%'),
        ('mean tension in cruise [N]', 'tension_mean_cruise', '.4f'),
        ('wire-constraint residual max [m]', 'wire_residual_max', '.3g'),
        ('slack transitions', 'slack_transitions', 'd'),
        ('stale / rejected / saturated commands', None, None),
        ('graph swaps', 'graph_swaps', 'd'),
        ('real-time factor (sim / wall)', 'real_time_factor', '.2f'),
    ]
    judged = {key: (op, b, ok) for key, _, op, b, ok, _ in targets.rows(m, targets.PAPER)}
    lines = [f"# Run summary: {m.get('mission') or 'unknown mission'}", '',
             f"Bag `{bag}`: {m['n_uavs']} UAVs, {m['steps']} steps, t = {m['t_start']:.2f} .. {m['t_end']:.2f} s, "
             f"t_settle = {m['t_settle']:g} s.", '',
             '| metric | value | bound | ok |', '|---|---|---|---|']
    for label, key, spec in rows:
        if key is None:
            val = f"{m['stale_commands']} / {m['rejected_commands']} / {m['saturated_commands']}"
            lines.append(f'| {label} | {val} | | |')
            continue
        v = m.get(key)
        if isinstance(v, float) and spec == 'd':
            spec = '.0f'
        val = fmt(v, spec) if isinstance(v, (int, float)) else 'n/a'
        if key in judged:
            op, b, ok = judged[key]
            lines.append(f"| {label} | {val} | {op} {fmt(b, spec if '%' in spec else 'g')} | {'yes' if ok else '**no**'} |")
        else:
            lines.append(f'| {label} | {val} | | |')
    rates = m.get('gamma_messages_per_s') or {}
    if rates:
        cruise = m.get('gamma_messages_per_s_cruise') or {}
        lines += ['', 'γ messages per second per agent (whole run; in cruise): ' + ', '.join(
            f"UAV {i}: {rates[i]:.1f}; {cruise.get(i, float('nan')):.1f}" for i in sorted(rates)) + '.']
    if m.get('graphs'):
        lines += ['', 'Graphs in force: ' + ', '.join(
            f"{g['name']} (rev {g['revision']}, t = {g['t']:.2f} s)" for g in m['graphs']) + '.']
    if m.get('fault'):
        lines += fault_summary_lines(m['fault'])
    if m.get('ground'):
        lines += ground_summary_lines(m['ground'])
    return '\n'.join(lines) + '\n'


def ground_summary_lines(g):
    """The summary.md section of a mission from the ground and back (g: metrics['ground'],
    jsonable): the phases, the targets (GROUND_TARGETS) and TRANSPORT's issue-6 bounds."""
    lines = ['', '## From the ground and back', '',
             'The table above judges the whole run, phases on the ground included; the issue-6 bounds are '
             'TRANSPORT\'s, judged below on its window alone (time counted from its start).', '']
    tl = g.get('phases') or []
    dur = g.get('phase_durations') or {}
    lines.append('Phases: ' + (', '.join(f"{bagmetrics.phase_name(p)} from {t0:.2f} s"
                                         f" ({dur.get(bagmetrics.phase_name(p), float('nan')):.2f} s)"
                                         for t0, p, _ in tl) or 'none') + '.')
    lines.append(f"Final phase: {g.get('final_phase')}" + (f"; HOLD: {g['hold_reason']}" if g.get('hold_reason') else '')
                 + '.')
    if not g.get('agents_agree', True):
        lines.append(f"**The agents disagree on the phases** (UAV {', '.join(map(str, g.get('disagreeing_agents') or []))}"
                     f"): {g.get('disagreement', '')}.")
    tw = g.get('transport_window')
    if tw:
        lines.append(f'TRANSPORT: t = {tw[0]:.2f} .. {tw[1]:.2f} s, judged as a run of its own (time from its start).')
    lines += ['', '| target | value | bound | ok |', '|---|---|---|---|']
    for key, v, op, b, ok, desc in bagmetrics.ground_acceptance_table(g):
        if isinstance(v, bool) or isinstance(v, str) or v is None:
            val = 'n/a' if v is None else str(v)
            bound = f'{op} {b}'
        else:
            spec = '.3e' if abs(b) < 1e-3 else '.4g'
            val = fmt(v, spec)
            bound = f'{op} {fmt(b, "g")}'
        lines.append(f"| {desc.replace('|', chr(92) + '|')} | {val} | {bound} | {'yes' if ok else '**no**'} |")
    per = g.get('slack_transitions') or {}
    if per:
        lines += ['', 'Slack transitions per phase: ' + ', '.join(f'{k} {v}' for k, v in per.items()) + '.']
    if g.get('left_ground_phase') and g.get('left_ground_phase') != 'LIFT':
        lines.append(f"The load left the ground for good in {g['left_ground_phase']}, at "
                     f"{fmt(g.get('left_ground_time'), '.2f')} s (lift-off is counted from LIFT's start).")
    lines.append(f"Contact events: {g.get('contact_events', 0)} (load {g.get('load_contact_events', 0)}); "
                 f"model breaks: {g.get('model_breaks', 0)}.")
    return lines


def fault_summary_lines(f):
    """The summary.md section of a run that lost a vehicle (f: metrics['fault'], jsonable)."""
    after = f"from the last loss + {f['settle_after']:g} s"
    rows = [
        ('survivors', 'survivors', 'd'),
        ('re-planned move (transition_time) [s]', 'transition_time', 'g'),
        ('released wire tension after its release, max [N]', 'released_tension_max', '.3g'),
        ('load path error before the loss (from t_settle) [m]', 'load_path_error_before', '.3g'),
        ('load path error peak from the loss on [m]', 'load_path_error_peak', '.3g'),
        (f'load path error {after} [m]', 'load_path_error_after', '.3g'),
        ('coordination error peak from the loss on [m]', 'coordination_error_peak', '.3g'),
        (f'coordination error {after} [m]', 'coordination_error_after', '.3g'),
        (f'path-following error {after} [m]', 'path_error_after', '.3g'),
        (f'tension spread in cruise {after} (attached wires)', 'tension_spread_cruise_after', '.3%'),
        ('wire tension peak in the move (to + 2 s) [N]', 'tension_peak_transition', '.4g'),
        ('tension share before the loss, mean in cruise [N]', 'tension_share_before', '.4g'),
        (f'tension share of the survivors {after}, mean in cruise [N]', 'tension_share_after', '.4g'),
        ('peak / share', 'tension_peak_ratio', '.3f'),
        ('slack transitions from the loss on', 'slack_transitions_after_loss', 'd'),
        ('gamma at the end / gamma_end [m]', None, None),
        ('completed (last state finished, every survivor running or finished, none stale)', 'completed', None),
        ('rejected fault requests', 'rejected_faults', 'd'),
    ]
    lines = ['', '## Losing a vehicle', '',
             'Lost: ' + ', '.join(f"UAV {x['uav']} at t = {x['t']:g} s ({x['kind']})" for x in f['losses']) + '.',
             '', '| metric | value |', '|---|---|']
    for label, key, spec in rows:
        if key is None:
            val = f"{fmt(f.get('gamma_final'), '.2f')} / {fmt(f.get('gamma_end'), '.2f')}"
        elif spec is None:
            val = 'yes' if f.get(key) else '**no**'
        else:
            v = f.get(key)
            val = fmt(v, spec) if isinstance(v, (int, float)) and not isinstance(v, bool) else 'n/a'
        lines.append(f'| {label} | {val} |')
    return lines
