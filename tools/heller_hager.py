#!/usr/bin/python3
"""Empirical landslide-generated impulse waves: Heller & Hager (2010) and context formulas.

2D (flume) relations of Heller & Hager (2010), "Impulse product parameter in landslide generated
impulse waves", J. Waterway, Port, Coastal, Ocean Eng. 136(3), 145-155, as used in Heller et al.
(2009) VAW-Mitteilung 211 (Eqs. 3.12-3.16, 3.19):
  slide Froude number      F = V_s / sqrt(g h)
  relative thickness       S = s / h
  relative mass            M = rho_s V / (rho_w b h^2)   (2D: V / b is the slide's cross-section)
  impulse product          P = F S^(1/2) M^(1/4) cos(6 alpha / 7)^(1/2)
  maximum amplitude        a_M = (4/9) P^(4/5) h
  maximum height           H_M = (5/9) P^(4/5) h
  where                    x_M = (11/2) P^(1/2) h
  decay, x > x_M           H(x) = (3/4) (P (x/h)^(-1/3))^(4/5) h,  a(x) = (3/5) (P (x/h)^(-1/3))^(4/5) h
  impact velocity          V_s = sqrt(2 g dz_sc (1 - tan(delta) cot(alpha)))  (energy balance of the
                           slide centroid's drop dz_sc to the water line, bed friction angle delta)
Run-up of a solitary wave on a plane slope beta (Synolakis 1987, non-breaking):
  R = 2.831 cot(beta)^(1/2) (a/h)^(5/4) h,   valid while a/h <= 0.818 cot(beta)^(-10/9)
3D, for context only (Huber & Hager 1997, radial spreading from the impact, direction gamma
from the slide axis; transcribed from the literature, not checked against the paper here):
  H(r, gamma) = 0.88 sin(alpha) cos^2(2 gamma / 3) (rho_s/rho_w)^(1/4) (V / (b h^2))^(1/2)
                (r/h)^(-2/3) h
The 2D relations were fitted over F 0.86-6.83, S 0.09-1.64, M 0.11-10.02, P 0.17-8.13, alpha
30-90 deg (VAW-211 Table 3-2); estimate() reports which inputs fall outside.

  tools/heller_hager.py [--depth 130] [--thickness 4] [--area 600] [--drop 56] [--slope 47.2]
                        [--friction 0.38] [--distance 745] [--bank-slope 35] [--width 200]
"""
import argparse
import json
import math

G = 9.81
RHO_W = 1000.0
RANGES = {"F": (0.86, 6.83), "S": (0.09, 1.64), "M": (0.11, 10.02), "P": (0.17, 8.13),
          "alpha_deg": (30.0, 90.0)}


def impact_velocity(drop, alpha_deg, friction):
    """Slide centroid speed at the water line from the energy balance [m/s]."""
    a = math.radians(alpha_deg)
    eff = 1.0 - friction / math.tan(a)
    if eff <= 0:
        raise ValueError("tan(delta) = %g >= tan(alpha): the slide does not move" % friction)
    return math.sqrt(2.0 * G * drop * eff)


def impulse_product(velocity, thickness, area, depth, alpha_deg, rho_s):
    """F, S, M and P for a 2D slide of cross-section `area` [m^2] (= volume / width)."""
    F = velocity / math.sqrt(G * depth)
    S = thickness / depth
    M = rho_s * area / (RHO_W * depth ** 2)
    P = F * math.sqrt(S) * M ** 0.25 * math.sqrt(math.cos(math.radians(6.0 * alpha_deg / 7.0)))
    return {"F": F, "S": S, "M": M, "P": P}


def maxima(P, depth):
    return {"a_M": 4.0 / 9.0 * P ** 0.8 * depth, "H_M": 5.0 / 9.0 * P ** 0.8 * depth,
            "x_M": 5.5 * math.sqrt(P) * depth}


def decay(P, depth, x):
    """Wave height and amplitude at distance x from the impact (valid beyond x_M)."""
    q = (P * (x / depth) ** (-1.0 / 3.0)) ** 0.8
    return {"H": 0.75 * q * depth, "a": 0.6 * q * depth}


def runup_synolakis(amplitude, depth, beta_deg):
    cot = 1.0 / math.tan(math.radians(beta_deg))
    R = 2.831 * math.sqrt(cot) * (amplitude / depth) ** 1.25 * depth
    return R, amplitude / depth <= 0.818 * cot ** (-10.0 / 9.0)


def huber_hager_3d(alpha_deg, rho_s, volume, width, depth, r, gamma_deg=0.0):
    a, g = math.radians(alpha_deg), math.radians(gamma_deg)
    return (0.88 * math.sin(a) * math.cos(2.0 * g / 3.0) ** 2 * (rho_s / RHO_W) ** 0.25 *
            math.sqrt(volume / (width * depth ** 2)) * (r / depth) ** (-2.0 / 3.0) * depth)


def estimate(depth=130.0, thickness=4.0, area=600.0, drop=56.0, slope=47.2, friction=0.38,
             rho_s=2100.0, distance=745.0, bank_slope=35.0, width=200.0, velocity=None):
    v = impact_velocity(drop, slope, friction) if velocity is None else velocity
    p = impulse_product(v, thickness, area, depth, slope, rho_s)
    m = maxima(p["P"], depth)
    far = decay(p["P"], depth, distance) if distance > m["x_M"] else None
    bank_a = far["a"] if far else m["a_M"]
    R, ok = runup_synolakis(bank_a, depth, bank_slope)
    out = {"impact_velocity_m_s": v, **p, **{k + "_m": val for k, val in m.items()}}
    if far:
        out.update({"H_at_distance_m": far["H"], "a_at_distance_m": far["a"]})
    out.update({"runup_synolakis_m": R, "runup_non_breaking": ok,
                "H_3d_huber_hager_m": huber_hager_3d(slope, rho_s, area * width, width, depth,
                                                      distance),
                "outside_ranges": [k for k, (lo, hi) in RANGES.items()
                                   if not lo <= {**p, "alpha_deg": slope}[k] <= hi]})
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--depth", type=float, default=130.0, help="still-water depth h [m]")
    ap.add_argument("--thickness", type=float, default=4.0, help="slide thickness s [m]")
    ap.add_argument("--area", type=float, default=600.0, help="slide cross-section V/b [m^2]")
    ap.add_argument("--drop", type=float, default=56.0,
                    help="drop of the slide centroid to the water line [m]")
    ap.add_argument("--slope", type=float, default=47.2, help="slide slope alpha [deg]")
    ap.add_argument("--friction", type=float, default=0.38, help="bed friction tan(delta)")
    ap.add_argument("--density", type=float, default=2100.0, help="slide density [kg/m^3]")
    ap.add_argument("--velocity", type=float, help="impact velocity [m/s] (default: energy balance)")
    ap.add_argument("--distance", type=float, default=745.0, help="distance to the far bank [m]")
    ap.add_argument("--bank-slope", type=float, default=35.0, help="far bank slope [deg]")
    ap.add_argument("--width", type=float, default=200.0, help="slide width b, 3D only [m]")
    a = ap.parse_args()
    print(json.dumps(estimate(a.depth, a.thickness, a.area, a.drop, a.slope, a.friction,
                              a.density, a.distance, a.bank_slope, a.width, a.velocity), indent=2))


if __name__ == "__main__":
    main()
