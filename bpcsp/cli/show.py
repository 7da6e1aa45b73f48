"""``bpcsp show``: pictures of what priming does -- back-projections, a target's pose space."""

from __future__ import annotations

from ..errors import BpcspError
from ._common import add_camera_args, camera_from_args, check_picture_out, write_picture

__all__ = ["register", "run"]


def register(sub) -> None:
    sh = sub.add_parser("show", help="draw back-projections or a target's pose space "
                                     "(thesis fig. 4.1)")
    sh.add_argument("what", choices=["backprojections", "pose-space"])
    sh.add_argument("--model", default="outlet_cover", help="(backprojections)")
    sh.add_argument("--target", default="outlet", help="(pose-space)")
    sh.add_argument("--wall", action="store_true",
                    help="(pose-space) detect the wall in --image and bind it first")
    sh.add_argument("--fraction", type=float, default=0.5, help="(pose-space) sampler density")
    sh.add_argument("--image")
    sh.add_argument("--out", default="backprojections.png")
    add_camera_args(sh)
    sh.set_defaults(func=run)


def run(args) -> int:
    from ..engine import prime, thesis_pose_samples
    from ..model import ObjectModel
    from ._draw import draw_backprojections

    check_picture_out(args.out, args.image, args.camera, args.urdf, args.model,
                      *(args.ontology or []), flag="--out",
                      cv2_writer=args.what == "backprojections")
    camera, pose = camera_from_args(args)
    image = None
    if args.image:
        from ..io import read_image

        # checked before decoding, decoded as detect decodes it (a second cv2.imread
        # turned an EXIF orientation into a rotated picture)
        image = read_image(args.image, size=(camera.width, camera.height))
    if args.what == "backprojections":
        model = ObjectModel.load(args.model)
        primed = prime(model, camera, pose, thesis_pose_samples(pose))
        write_picture(args.out, draw_backprojections(image, primed), flag="--out")
        print(f"{len(primed)} back-projections of {model.name} -> {args.out}")
        return 0
    # pose-space: the target's live pose space, optionally after binding a detected wall
    from ..constraints import SceneGraph, load_ontology
    from ._draw import plot_pose_space

    onto = load_ontology()
    scene = SceneGraph(onto, camera, pose)
    if args.wall:
        if image is None:
            raise BpcspError("--wall needs --image to detect the wall in")
        from ..detectors import detect_wall

        wall = detect_wall(image, camera, pose)
        if not wall:
            raise BpcspError(f"no wall found: {getattr(wall, 'reason', '')}")
        scene.bind("wall", wall.pose)
    ps = scene.pose_space(args.target)
    if ps.empty:
        print(f"{args.target}: pose space empty: {ps.reason}")
        return 0
    samples = ps.sample(fraction=args.fraction)
    primed = prime(ps.model, camera, pose, samples)
    plot_pose_space(ps, primed, args.out, image=image)
    print(f"{args.target}: free {ps.free}, bounds {ps.bounds}, {len(samples)} samples, "
          f"{len(primed)} back-projections -> {args.out}")
    return 0
