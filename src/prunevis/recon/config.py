"""Every parameter of the reconstruction pipeline, in one dataclass with documented defaults.

Lengths are metres, angles degrees (labelled ``_deg``). docs/reconstruction.md has the same table.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from ..errors import PrunevisError


@dataclass(frozen=True)
class ReconConfig:
    """Parameters of ``prunevis.recon.pipeline.reconstruct``.

    Clouds (recon/depth.py): depth outside [min_depth_m, max_depth_m] is background; clouds are thinned to
    ``voxel_m``, or a voxel grown until at most ``max_points`` remain (a large scan); points farther than
    ``outlier_std`` standard deviations from their ``outlier_neighbors`` nearest neighbours are flying pixels
    and dropped; the floor is the largest plane within ``floor_tilt_deg`` of horizontal, points within
    ``floor_distance_m`` of it (or below) are removed; so are up to four near-vertical planes (normal within
    ``wall_tilt_deg`` of horizontal) holding at least ``wall_min_fraction`` of the points (walls, a backdrop);
    points farther than ``max_radius_m`` from the trunk axis are background.

    Merge (recon/merge.py): ``merge_initial`` "auto" uses the views' poses when every view has one,
    else the skeleton features; "skeleton" always uses the features; "poses" requires poses. ICP on
    the skeletons (trunk centres and branch axes) with correspondences up to ``icp_distance_m``; all
    trunk centres together weigh ``trunk_weight`` times all branch samples. Views with poses keep them
    when the skeletons agree at the poses within ``pose_trust_m`` (trimmed RMS of the skeleton
    points; ICP's own accuracy is about 2 deg, so it only corrects poses that are clearly off).
    The views overlap when, after alignment, at least ``overlap_min_fraction`` of the second view's
    trunk centres (in the height span both trunks cover, at least 10 cm) lie within
    ``overlap_distance_m`` of the first view's trunk axis; otherwise the run fails.

    Trunk (recon/circles.py): layers of ``trunk_layer_m`` parallel to the ground from
    ``trunk_start_m`` above it; one RANSAC circle per layer (``ransac_iterations`` hypotheses,
    inliers within ``circle_inlier_m``); the adaptive window keeps points within
    ``window_radius_factor`` x the neighbours' radius + ``window_margin_m`` of the predicted centre;
    a circle whose radius differs from the neighbours' median by more than ``radius_jump`` (fraction)
    is rejected, and so is one whose centre is more than ``centre_jump`` radii from where the circles
    below predict it; ``max_missed_layers`` rejected layers in a row end the trunk, which is then
    picked up again above the gap where it goes on; no trunk circle is wider than ``trunk_taper_cap``
    x the median of the lowest five; a leader's trunk that is, or that grows anywhere to more than
    ``1 + trunk_growth`` x the narrowest of the ``trunk_growth_m`` below (a limb running beside it taken
    into its layers), is fitted again with both limits (recon/topology.py). The predicted circle
    counts as ``prior_weight`` points in the RANSAC score and the refinement (0: off). When the
    points' robust spread about the fitted trunk surface times ``noise_inlier_factor`` exceeds the
    inlier distances, the trunk is refitted and the branches fitted with that wider inlier distance.

    Segmentation (recon/segment.py): trunk points are within the trunk radius + ``trunk_clearance_m``
    of its axis; the rest is split into pieces connected within ``cluster_eps_m`` (or
    ``cluster_spacing_factor`` x the point spacing when that is larger; the point spacing is the
    30th percentile of nearest-neighbour distances); a piece with at
    least ``min_branch_points`` points that comes within ``attach_distance_m`` of the trunk surface is
    a primary branch; a piece that meets the trunk in places more than ``union_merge_m`` apart is split
    between them (two branches whose tips touch), nearer places are one union. Pieces that do not reach
    the trunk (a branch cut by a gap in the data) join the branch piece they come within ``bridge_m`` of.

    Branches (recon/cylinders.py): a RANSAC cylinder (``cylinder_iterations`` hypotheses, inliers
    within ``cylinder_inlier_m``) on the first ``cylinder_length_m`` of the branch gives its growing
    direction; one RANSAC circle on all points of its first ``branch_start_m`` (seen along that
    direction) starts the stack; layers of ``branch_layer_m`` along it (or ``branch_spacing_factor`` x the point
    spacing when that is larger); radii are smoothed with a running median of
    ``radius_median`` circles.

    Fit (recon/fit_figures.py): the share of the points within ``fit_within_m`` of the model surface and
    their median distance to it; a branch's support is the points nearer to it than to any other part and
    within ``support_distance_m`` of its surface; it is low-support when fewer than ``low_support_points``
    of them lie in its first ``support_length_m`` from its first circle.
    """

    min_depth_m: float = 0.5
    max_depth_m: float = 4.5
    voxel_m: float = 0.003
    max_points: int = 400_000
    outlier_neighbors: int = 12
    outlier_std: float = 2.5
    floor_distance_m: float = 0.02
    floor_tilt_deg: float = 20.0
    wall_tilt_deg: float = 20.0
    wall_min_fraction: float = 0.1
    max_radius_m: float = 2.0
    merge_initial: str = "auto"
    icp_distance_m: float = 0.05
    trunk_weight: float = 3.0
    pose_trust_m: float = 0.01
    overlap_distance_m: float = 0.02
    overlap_min_fraction: float = 0.3
    trunk_layer_m: float = 0.02
    trunk_start_m: float = 0.03
    ransac_iterations: int = 200
    circle_inlier_m: float = 0.003
    window_radius_factor: float = 1.4
    window_margin_m: float = 0.01
    radius_jump: float = 0.35
    centre_jump: float = 0.5
    prior_weight: float = 3.0
    noise_inlier_factor: float = 1.5
    max_missed_layers: int = 8
    trunk_taper_cap: float = 1.3
    trunk_growth: float = 0.25
    trunk_growth_m: float = 1.0
    trunk_clearance_m: float = 0.012
    cluster_eps_m: float = 0.012
    cluster_spacing_factor: float = 3.5
    min_branch_points: int = 15
    primary_length_factor: float = 4.0
    primary_shape_factor: float = 8.0
    attach_distance_m: float = 0.04
    bridge_m: float = 0.07
    union_merge_m: float = 0.04
    cylinder_iterations: int = 300
    cylinder_inlier_m: float = 0.003
    cylinder_length_m: float = 0.15
    branch_start_m: float = 0.04
    branch_layer_m: float = 0.01
    branch_spacing_factor: float = 2.5
    radius_median: int = 5
    fit_within_m: float = 0.01
    support_distance_m: float = 0.02
    support_length_m: float = 0.10
    low_support_points: int = 30
    seed: int = 0

    def replace(self, **changes: Any) -> ReconConfig:
        """A copy with ``changes``; unknown names raise PrunevisError."""
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise PrunevisError(f"unknown reconstruction parameter(s): {', '.join(unknown)}")
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)
