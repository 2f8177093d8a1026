"""``pendulab track VIDEO [--markers M] [--calibration C] [--l20 L] -o tracks.nc``."""

from __future__ import annotations


def track_cli(args) -> int:
    from pendulab import progress
    from pendulab.vision.track import track_main

    return track_main(args.video, args.markers, args.calibration, args.output, l20=args.l20,
                      progress=progress.enabled())
