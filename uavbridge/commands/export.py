"""``uavbridge export``: write a checkpoint's actor to ONNX for torch-free flight."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("export", help="export a checkpoint's actor to ONNX (fly it without torch)",
                       description=__doc__)
    p.add_argument("policy", help="a .pt checkpoint (a bare name resolves in the packaged policies/)")
    p.add_argument("--onnx", required=True, help="the .onnx file to write")
    return p


def run(args: argparse.Namespace) -> int:
    from uavbridge.errors import UserError
    from uavbridge.policies.onnx_export import export_onnx
    if not args.onnx.endswith(".onnx"):
        raise UserError(f"--onnx {args.onnx}: the file name must end in .onnx")
    meta = export_onnx(args.policy, args.onnx)
    print(f"{args.policy} → {args.onnx}: {meta['mission']} · {meta.get('algo', '?')} · "
          f"{meta.get('actor_frame', 'world')} frame · observation spec "
          f"v{meta['obs_spec'].get('version')} · flight hash "
          f"{str(meta.get('flight_hash', meta['mission_hash']))[:12]}")
    return 0
