"""Pieces shared by cmd_estimate.py and estimate_more.py (`cfindi estimate`)."""
from __future__ import annotations

import argparse

#: the firmware's sensor low-passes (sensors_bmi088_bmp3xx.c lpf2p: gyro 80 Hz, acc 30 Hz)
FW_GYRO_LPF_HZ = 80.0
FW_ACC_LPF_HZ = 30.0


def _span(args: argparse.Namespace) -> tuple[float, float] | None:
    if args.t0 is None and args.t1 is None:
        return None
    return (float("-inf") if args.t0 is None else args.t0,
            float("inf") if args.t1 is None else args.t1)


def _has_rpm(log) -> bool:
    from cfindi.ident.rpm import has_rpm

    return has_rpm(log)
