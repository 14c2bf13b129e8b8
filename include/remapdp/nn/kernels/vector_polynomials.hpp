// The polynomials of the SIMD row kernels' exp and erf, shared by every ISA's.
#pragma once



namespace remapdp::nn::kernels {

// The vector rows' polynomials, highest degree first, evaluated by Horner's rule on every ISA:
// Cephes expf (x = n ln2 + r with ln2 in two parts, e^r = 1 + r + r^2 p(r)) and Eigen's erf
// (erf(x) = x P(x^2) / Q(x^2) on [-4, 4]).
inline constexpr float kLog2e = 1.44269504088896341f;
inline constexpr float kLn2High = 0.693359375f;
inline constexpr float kLn2Low = -2.12194440e-4f;
inline constexpr float kExpPolynomial[] = {1.9875691500e-4f, 1.3981999507e-3f, 8.3334519073e-3f,
                                           4.1665795894e-2f, 1.6666665459e-1f, 5.0000001201e-1f};
inline constexpr float kErfNumerator[] = {-2.72614225801306e-10f, 2.77068142495902e-08f, -2.10102402082508e-06f,
                                          -5.69250639462346e-05f, -7.34990630326855e-04f, -2.95459980854025e-03f,
                                          -1.60960333262415e-02f};
inline constexpr float kErfDenominator[] = {-1.45660718464996e-05f, -2.13374055278905e-04f, -1.68282697438203e-03f,
                                            -7.37332916720468e-03f, -1.42647390514189e-02f};

}  // namespace remapdp::nn::kernels
