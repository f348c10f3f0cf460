// pvcoat/estimation/msckf/storage.hpp — the filter's large matrices as plain
// arrays that Eigen sees through a Map.
//
// Eigen bounds every fixed-size object by EIGEN_STACK_ALLOCATION_LIMIT
// (128 KiB by default) wherever it lives, since the same type could be a
// local: Matrix<S, R, C>, and Matrix<S, Dynamic, Dynamic, 0, R, C> with its
// R x C buffer. E5's 40-landmark covariance is 316 KiB in double, so as an
// Eigen member it needed the limit raised in every translation unit of a
// program (one definition rule). An array member is not bounded, and a Map of
// the same matrix type with that type's alignment is the same expression to
// Eigen (sizes, strides, alignment), so the kernels and the arithmetic are
// those of the matrix itself. An expression that would still put a temporary
// of such a size on the stack (an .eval(), a product without noalias()) stops
// at Eigen's own static assertion, as it should.
//
// The storage lives where the filter lives (static storage or allocated once,
// estimation/msckf.hpp); nothing here allocates.
//
// Why the update kernels keep each configuration's sizes instead of running on
// dynamic-size views (which would compile them once per Scalar): Eigen sizes a
// matrix product's packing buffers from the operands' compile-time maximum
// sizes. Known maxima (these Maps, Eigen's max-size matrices) give fixed
// arrays; dynamic sizes give buffers on the stack up to
// EIGEN_STACK_ALLOCATION_LIMIT and on the heap above it (gemm_blocking_space
// and ei_declare_aligned_stack_constructed_variable in Eigen's
// products/GeneralMatrixMatrix.h). E5's update products need about 300 KB
// each, so dynamic views would allocate at frame rate. The same fixed arrays
// are why a thread that runs update() needs stack for them: about 0.6 MB for
// E5's filter, about 0.1 MB for the default one.
#pragma once

#include <cstddef>

#include <Eigen/Core>

namespace pvcoat::estimation {

/// A Rows x Cols matrix (Eigen::Dynamic: resized at run time up to
/// MaxRows x MaxCols) stored as an array.
template <typename Scalar, int Rows, int Cols, int MaxRows = Rows, int MaxCols = Cols>
class MatrixStorage {
  static_assert(MaxRows > 0 && MaxCols > 0, "MatrixStorage: a finite capacity");
  static_assert((Rows == Eigen::Dynamic || Rows == MaxRows) && (Cols == Eigen::Dynamic || Cols == MaxCols),
                "MatrixStorage: a fixed size is its own capacity");

 public:
  /// The matrix type Eigen sees; named, never constructed.
  using Matrix = Eigen::Matrix<Scalar, Rows, Cols, 0, MaxRows, MaxCols>;
  /// The alignment Eigen gives that type, so that the Map evaluates alike.
  static constexpr int kAlignment = Eigen::internal::traits<Matrix>::Alignment;
  using View = Eigen::Map<Matrix, kAlignment>;
  using ConstView = Eigen::Map<const Matrix, kAlignment>;

  View view() { return View(data_, rows_, cols_); }
  ConstView view() const { return ConstView(data_, rows_, cols_); }
  ConstView cview() const { return view(); }
  /// The first rows x cols entries, column-major, as the matrix (as Eigen's
  /// resize of a matrix with a capacity; contents are not kept).
  void resize(int rows, int cols) {
    static_assert(Rows == Eigen::Dynamic || Cols == Eigen::Dynamic, "MatrixStorage: a fixed size cannot be resized");
    eigen_assert(rows >= 0 && rows <= MaxRows && cols >= 0 && cols <= MaxCols);
    rows_ = rows;
    cols_ = cols;
  }

 private:
  static constexpr std::size_t kAlignBytes =
      kAlignment > static_cast<int>(alignof(Scalar)) ? static_cast<std::size_t>(kAlignment) : alignof(Scalar);
  alignas(kAlignBytes) Scalar data_[static_cast<std::size_t>(MaxRows) * static_cast<std::size_t>(MaxCols)];
  int rows_ = Rows == Eigen::Dynamic ? 0 : Rows;
  int cols_ = Cols == Eigen::Dynamic ? 0 : Cols;
};

}  // namespace pvcoat::estimation
