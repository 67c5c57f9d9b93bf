# Size one job from `lhmm-mpi CASE --check` (its log on stdin): the work units (micro
# simulations of a tensile run, tasks of scene saos or calibrate), the modelled wall time
# T(R) on R ranks, and the nodes: from 1 node up (to the nodes the work fills and -v maxn), each
# further node count that shortens the run by more than 5% and keeps the parallel
# efficiency T(1 node)/(n T(n nodes)) at -v eff or above; a job that cannot be continued
# (-v continuable=0) gets more nodes if that is what keeps it within -v maxt.
# Prints: units|what|nodes|ranks|seconds|efficiency|note
function fail(msg) { print "error: " msg > "/dev/stderr"; bad = 1; exit 2 }
function ceil(x) { return (x == int(x)) ? x : int(x) + 1 }
function list(s, a,   n) {  # "[1.0, 2.0]" -> a[1..n]
    gsub(/[][,]/, " ", s)
    return split(s, a, " ")
}
function value(line) { sub(/^[^ ]+( [^ ]+)*   */, "", line); return line }  # after the key
/ dim [23],/ && !dim { match($0, / dim [23],/); dim = substr($0, RSTART + 5, 1) }
/^scene  / { scene = $2 }
/^particles \(fluid, wall\)/ { v = value($0); gsub(/,/, " ", v); split(v, pw, " "); np = pw[1] + pw[2] }
/^simulated time  / { ttot = value($0) + 0 }
/^steps \(estimate\)/ { steps = value($0) + 0 }
/^coupling interval, intervals per unit time/ { ipu = $NF + 0 }
/^micro simulations  / { split(value($0), ms, " "); msims = ms[1] + 0 }
/^cost estimate  / { v = value($0); split(v, cs, " "); cost = cs[1]; costunit = v }
/^memory, largest part/ {
    if (match($0, /\(([0-9]+)-particle/)) { boxn = substr($0, RSTART + 1, RLENGTH - 10) + 0 }
    if (match($0, /\(([0-9]+) task\(s\)/)) { memtasks = substr($0, RSTART + 1) + 0 }
}
/^frequencies  / { nf = list(value($0), om) }
/^frequencies \(the simulated window\)/ { v = $0; sub(/^.*\) +/, "", v); nf = list(v, om) }
/^replicas  / { reps = value($0) + 0 }
/^realizations  / { reps = value($0) + 0 }
/^tasks  / { ntasks = value($0) + 0 }
/^particles per realization/ { boxn = value($0) + 0 }
/^particles per replica/ { boxn = value($0) + 0 }
/^K_s of the sweep/ { nks = list(value($0), tmp) }
/^c_d of the sweep/ { ncd = list(value($0), tmp) }
/^phi_gel of the sweep/ { nphi = list(value($0), tmp) }
/^sdpd.eta of the sweep/ { neta = list(value($0), tmp) }
/^K_s [^ ]+, eta [^ ]+: dt/ {
    # K_s k, eta e: dt ... ; S SAOS + <= F formation steps per realization (k outer, eta inner)
    nk++
    if (match($0, /; [0-9]+ SAOS/)) { saos[nk] = substr($0, RSTART + 2) + 0 }
    if (match($0, /<= [0-9]+ formation/)) { form[nk] = substr($0, RSTART + 3) + 0 }
}
# The model's measured constants, as the plan states them (src/scene/cost.rs): the micro
# rate per core (used when -v rate is 0), the macro rate per macro rank and the exchange's
# cost per worker and interval [s].
function after(line, word,   rest, parts) {
    rest = substr(line, index(line, word " ") + length(word) + 1)
    split(rest, parts, " ")
    return parts[1] + 0
}
/^cost model  / { MODELRATE = after($0, "micro"); MACRORATE = after($0, "macro"); MSGCOST = after($0, "exchange") }
# Tensile, per coupling interval (synchronous): the micro boxes of the busiest rank,
# ceil(M/R), each its steps (no per-interval overhead: the boxes keep their neighbour lists
# across intervals); the macro steps on the macro ranks (one per 20 000 particles); MSGCOST
# per worker for the exchange.
function t_tensile(R,   per_box, micro, macro, msg, m) {
    per_box = cost / msims                 # particle-steps per unit time of one box
    micro = ceil(msims / R) * per_box * ttot / rate
    m = ceil(np / 20000)
    macro = np * (steps > ttot * ipu ? steps : ttot * ipu) / (m * MACRORATE)
    msg = ttot * ipu * R * MSGCOST
    return micro + macro + msg
}
# Round-robin tasks (lhmm-mpi distributes task t to rank t mod R), cost c[t].
function t_tasks(R,   r, t, s, worst) {
    worst = 0
    for (r = 0; r < R && r < ntasks; r++) {
        s = 0
        for (t = r; t < ntasks; t += R) s += c[t]
        if (s > worst) worst = s
    }
    return worst / rate
}
function T(R) { return scene == "tensile" ? t_tensile(R) : t_tasks(R) }
END {
    if (bad) exit 2
    if (!dim) fail("no dimension in the --check output")
    if (!ntasks) ntasks = memtasks  # scene saos states its tasks on the memory line
    if (!MODELRATE || !MACRORATE || !MSGCOST) fail("no cost model in the --check output")
    if (rate == 0) rate = MODELRATE
    if (scene == "tensile") {
        if (!msims || cost == "" || cost == "unknown" || !ttot || !ipu || !boxn)
            fail("the --check output lacks the micro simulations, cost, simulated time, coupling interval or box size")
        if (costunit !~ /per unit macro time/) fail("unexpected cost estimate: " costunit)
        units = msims; what = "micro simulations"
    } else if (scene == "saos") {
        if (!nf || !reps || !ntasks || cost == "") fail("the --check output lacks the frequencies, replicas, tasks or cost")
        inv = 0; for (i = 1; i <= nf; i++) inv += 1 / om[i]
        # Tasks: (frequency outer, replica inner); any beyond are the amplitude sweep at the
        # top frequency. A task costs its share of one replica of the SAOS, by period.
        top = 0; for (i = 1; i <= nf; i++) if (om[i] > top) top = om[i]
        for (t = 0; t < ntasks; t++) {
            w = (t < nf * reps) ? om[int(t / reps) + 1] : top
            c[t] = cost / reps * (1 / w) / inv
        }
        units = ntasks; what = "tasks"
    } else if (scene == "calibrate") {
        if (!nf || !reps || !ntasks || !nk || !boxn || !nks || !ncd) fail("the --check output lacks the sweep, frequencies, tasks or steps")
        if (!nphi) nphi = 1
        if (!neta) neta = 1
        inv = 0; for (i = 1; i <= nf; i++) inv += 1 / om[i]
        # Task t: sweep point t / (F R), frequency (t / R) mod F, realization t mod R;
        # points: eta outer, phi_gel, K_s, c_d inner; the K_s lines: K_s outer, eta inner.
        # Every task is charged the formation of its realization (a rank forms it once).
        for (t = 0; t < ntasks; t++) {
            p = int(t / (nf * reps)); w = om[(int(t / reps) % nf) + 1]
            ki = int(p / ncd) % nks; ei = int(p / (ncd * nks * nphi))
            k = ki * neta + ei + 1
            c[t] = boxn * (saos[k] * (1 / w) / inv + form[k])
        }
        units = ntasks; what = "tasks"
    } else fail("cannot size scene " scene)
    nmax = ceil(units / cores)
    if (maxn && nmax > maxn) nmax = maxn
    r1 = (units < cores ? units : cores); t1 = T(r1)
    best = 1; tbest = t1
    for (n = 2; n <= nmax; n++) {
        r = (units < n * cores ? units : n * cores)
        tn = T(r)
        if (t1 / (n * tn) >= eff && tn < 0.95 * tbest) { best = n; tbest = tn }
    }
    note = ""
    if (!continuable) {
        r = (units < best * cores ? units : best * cores)
        if (T(r) * safety + lead > maxt) {
            for (n = best + 1; n <= nmax; n++) {
                r = (units < n * cores ? units : n * cores)
                if (T(r) * safety + lead <= maxt) { best = n; note = "more nodes than efficient, to fit --max-time"; break }
            }
        }
    }
    r = (units < best * cores ? units : best * cores)
    printf "%d|%s|%d|%d|%.0f|%.2f|%s\n", units, what, best, r, T(r), t1 / (best * T(r)), note
}
