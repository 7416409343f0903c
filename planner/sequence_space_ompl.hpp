// The OMPL side of the sequence problem (see planner/sequence_space.hpp for the model): the state
// space of grasps, its sampler, validity checker, motion validator, objective and goal. Needs
// OMPL's include path (private to regrasp::planner).
#pragma once

#include "planner/sequence_space.hpp"

#include <ompl/base/Goal.h>
#include <ompl/base/MotionValidator.h>
#include <ompl/base/OptimizationObjective.h>
#include <ompl/base/StateSampler.h>
#include <ompl/base/StateSpace.h>
#include <ompl/base/StateValidityChecker.h>
#include <ompl/util/RandomNumbers.h>

namespace regrasp::planner {

// The OMPL state space of grasps (see the file comment).
class SequenceStateSpace : public ompl::base::StateSpace {
 public:
  class StateType : public ompl::base::State {
   public:
    GraspNode node;
    double hint = 0.0;  // sampler's tie-break for steering, in [0, 1); not part of the grasp
    bool raw = false;   // a uniform sample, not a grasp: farther than the range from every state
  };

  explicit SequenceStateSpace(std::shared_ptr<SequenceModel> model);

  SequenceModel& model() const { return *model_; }

  unsigned int getDimension() const override;
  double getMaximumExtent() const override;
  double getMeasure() const override { return 1.0; }
  void enforceBounds(ompl::base::State*) const override {}
  bool satisfiesBounds(const ompl::base::State* state) const override;
  void copyState(ompl::base::State* destination, const ompl::base::State* source) const override;
  // Phase difference, plus assignment mismatch, plus contact displacement of common fingers;
  // beyond getMaximumExtent() for raw samples and for grasps no regrasp joins (see the definition).
  double distance(const ompl::base::State* a, const ompl::base::State* b) const override;
  bool hasSymmetricDistance() const override { return false; }  // b -> a is 0.1 farther
  bool equalStates(const ompl::base::State* a, const ompl::base::State* b) const override;
  // Steering: the regrasp of `from` toward `to` (t is ignored: a motion is one regrasp).
  void interpolate(const ompl::base::State* from, const ompl::base::State* to, double t,
                   ompl::base::State* state) const override;
  bool hasSymmetricInterpolate() const override { return false; }
  ompl::base::StateSamplerPtr allocDefaultStateSampler() const override;
  ompl::base::State* allocState() const override;
  void freeState(ompl::base::State* state) const override;

  static const GraspNode& node(const ompl::base::State* s) {
    return s->as<StateType>()->node;
  }

 private:
  double base_distance(const GraspNode& a, const GraspNode& b) const;
  double base_bound() const;
  std::shared_ptr<SequenceModel> model_;
  double radius_ = 1.0;
};

// Samples: a phase uniformly; then, after the continuation analysis, one of that phase's grasps
// on a complete sequence (else an assignment and contact points uniform in arc length); a hint.
class SequenceStateSampler : public ompl::base::StateSampler {
 public:
  explicit SequenceStateSampler(const SequenceStateSpace* space);
  void sampleUniform(ompl::base::State* state) override;
  void sampleUniformNear(ompl::base::State* state, const ompl::base::State* near,
                         double distance) override;
  void sampleGaussian(ompl::base::State* state, const ompl::base::State* mean,
                      double stdDev) override;

 private:
  void sample_in_phase(ompl::base::State* state, int phase);
  const SequenceStateSpace* sequence_space_;
};

// Valid: the root, or a grasp that passes check_grasp across its phase.
class SequenceValidityChecker : public ompl::base::StateValidityChecker {
 public:
  SequenceValidityChecker(const ompl::base::SpaceInformationPtr& si,
                          std::shared_ptr<SequenceModel> model);
  bool isValid(const ompl::base::State* state) const override;

 private:
  std::shared_ptr<SequenceModel> model_;
};

// A motion is valid when b is the regrasp the model places from a (SequenceModel::reaches) and b is valid.
class SequenceMotionValidator : public ompl::base::MotionValidator {
 public:
  SequenceMotionValidator(const ompl::base::SpaceInformationPtr& si,
                          std::shared_ptr<SequenceModel> model);
  bool checkMotion(const ompl::base::State* s1, const ompl::base::State* s2) const override;
  bool checkMotion(const ompl::base::State* s1, const ompl::base::State* s2,
                   std::pair<ompl::base::State*, double>& lastValid) const override;

 private:
  std::shared_ptr<SequenceModel> model_;
};

// The objective ("paper" or "min_mu", see the file comment).
class SequenceObjective : public ompl::base::OptimizationObjective {
 public:
  SequenceObjective(const ompl::base::SpaceInformationPtr& si, std::shared_ptr<SequenceModel> model);
  ompl::base::Cost stateCost(const ompl::base::State*) const override { return identityCost(); }
  ompl::base::Cost motionCost(const ompl::base::State* s1, const ompl::base::State* s2) const override;
  ompl::base::Cost combineCosts(ompl::base::Cost c1, ompl::base::Cost c2) const override;
  ompl::base::Cost identityCost() const override { return ompl::base::Cost(0.0); }
  bool isSymmetric() const override { return false; }

 private:
  std::shared_ptr<SequenceModel> model_;
};

// Goal: a valid grasp of the last phase (it holds through to the end of the motion).
class SequenceGoal : public ompl::base::Goal {
 public:
  SequenceGoal(const ompl::base::SpaceInformationPtr& si, std::shared_ptr<SequenceModel> model);
  bool isSatisfied(const ompl::base::State* st) const override;
  bool isSatisfied(const ompl::base::State* st, double* distance) const override;

 private:
  std::shared_ptr<SequenceModel> model_;
};

}  // namespace regrasp::planner
