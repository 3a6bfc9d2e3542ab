#pragma once
// The second jaw family, "sculpted": a newborn upper jaw built on another principle than the
// height-field model of jaw_model.h, so that a network or a registration tuned on one family can
// be measured on the other.
//
// The jaw is a solid (the plaster of a cast), the region where an implicit function is negative:
//   - the alveolar ridge is a swept tube of varying, lobed cross-section along a spline crest that
//     wanders, hooks inwards at the back and tilts against the base; its buccal bulge may reach
//     beyond the base's wall, which gives undercuts (surface facing away from the viewer);
//   - the vault fills the arch above a dome, blended into the ridge;
//   - the base block is trimmed with vertical walls close to the ridge (no vestibular sulcus, no
//     land), a flat top and a posterior cut;
//   - each cleft is carved out of it: at the ridge a notch from 1 to 12 mm deep with walls of
//     35–85°, behind it a slot or one wide U-shaped valley merged with the vault, or nothing
//     (cleft of the lip and alveolus); a cleft may be bridged at the crest;
//   - the segments move: the lesser collapses and rises, the premaxilla protrudes;
//   - relief at 1–4 mm, plaster bubbles and nodules.
// The zero set is meshed by marching tetrahedra on a regular lattice and then remeshed
// isotropically (CGAL), as lab scanners deliver. Calibrated against ../shared/REAL_CASTS.md.
#include "anatomy/phantom.h"

namespace cleftplate {

/// A phantom of the sculpted family (PhantomOptions::family == PhantomFamily::Sculpted), in the
/// canonical frame and then in its pose. Deterministic for its options; uclp right is the mirror
/// image of uclp left with the same seed.
Phantom make_sculpted_phantom(const PhantomOptions& options);

}  // namespace cleftplate
