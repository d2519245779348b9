"""
Command line: ``python -m thickwrap_ros VERB ...``; each verb lives in its layer.

sweep     solve the configured muscles over a range of humerus angles (offline.sweep)
process   answer a recording (rosbag2 bag, MCAP or CSV) offline: tables, figures, review
          (offline.process)
emg       raw EMG (CSV) to excitation and activation, with figures (offline.emg)
inspect   say what a Rerun recording (.rrd) holds: samples per muscle, time span
          (review.reader)
recover   copy what a recording cut short by a crash holds into a whole file (review.reader)
fit       fit muscle geometry to moment-arm (and length) tables (calibration.fit)
target    write such a table from an OpenSim model (calibration.osim_target; needs opensim)
validate  the thesis' published numbers and closed forms next to ours (tools.validate)
bench     speed figures: tracker, cold solve, bead chain, node end to end (tools.bench)
chapter4  bead chain vs continuous on the slider-crank of Chapter 4 (tools.chapter4)
params    the parameter tables of thickwrap_node and abduction_source (tools.params)
compile   compile the solver kernels into numba's cache (tools.compile; setup.sh runs it)
"""

from __future__ import annotations

import argparse
import sys

from .calibration import fit, osim_target
from .model.spec import ConfigError
from .offline import emg, process, sweep
from .review import reader
from .tools import bench, chapter4, compile as compile_kernels, params, validate

#: The modules that register the verbs, in the order of the help text.
VERBS = (sweep, process, emg, reader, fit, osim_target, validate, bench, chapter4, params,
         compile_kernels)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog='python -m thickwrap_ros',
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = ap.add_subparsers(dest='command', required=True)
    for module in VERBS:
        module.add_parser(sub)
    args = ap.parse_args(argv)
    try:
        return args.func(args)
    except (ConfigError, OSError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
