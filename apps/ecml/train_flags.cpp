/// `ecml train`'s flags: the data, each training hyper-parameter as a flag over its config field,
/// the processes of a distributed run and --evaluate-only's search.
#include <string>

#include "cascade_flags.h"
#include "command.h"
#include "config_flag.h"
#include "train_args.h"

namespace ecml::app {

void AddTrainFlags(CLI::App* cmd, TrainArgs* a) {
  using C = train::TrainConfig;  // flags name their config field as &C::group, &C::Group::field
  cmd->add_option("--drive", a->drives, "KITTI raw drive folder, or DRIVE@MAP (repeatable)");
  cmd->add_option("--map", a->map, "georeferenced satellite map for --drive values without @MAP");
  cmd->add_option("--data", a->data_dirs, "`ecml simulate` output folder: its drive_* with its map.tif (repeatable)");
  cmd->add_option("--route", a->routes, "a route in the ECML authors' layout, on the map it carries (repeatable)");
  AddProtocolFlags(cmd, &a->protocol, "with --fold: train on that fold's training places of this protocol "
                                      "(configs/protocols/*.yaml), prepared when missing");
  cmd->add_option("--fold", a->fold, "--protocol: the fold whose training places are the data");
  cmd->add_flag("--adapt", a->adapt,
                "--protocol --fold: train on the fold's adaptation places instead (other drives of its test "
                "area, as a user adapting a model to their area has; use with --init-from)");
  cmd->add_option("--out", a->out, "output folder (model, checkpoints, log)");
  cmd->add_option("--config", a->config_file, "YAML config with any hyper-parameters (flags override it)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--resume", a->resume, "continue from the newest OUT/ckpt_*.ckpt (same result as an uninterrupted run)");
  cmd->add_option("--init-from", a->init_from,
                  "start from this model file's weights and normalisation (fresh optimiser, step 0); "
                  "its architecture, tile and BEV channels must be the config's; a BEV height threshold "
                  "(model.height_reference, min_height_m) of its own gives way to the config's")
      ->check(CLI::ExistingFile)
      ->excludes("--resume");
  cmd->add_flag("--no-progress", a->no_progress, "no progress bar");
  Flag(*cmd, *a, "--model", &C::model, &C::Model::arch,
       "architecture: ecml-ct (CCT-2/3x2), cct-4, cct-7, ecml-cnn, siamese (dense two-tower), classifier (the paper's "
       "match/no-match ResNet baseline; train it with --loss bce), rsl (the paper's RSL-Net baseline: a U-Net "
       "generates a lidar BEV from the map, scored by normalised correlation; train it with --loss generator-l1)");
  Flag(*cmd, *a, "--arch-options", &C::model, &C::Model::arch_options,
       "JSON object of architecture options, e.g. '{\"embed_dim\": 32}'");
  Flag(*cmd, *a, "--tile-px", &C::model, &C::Model::tile_px, "tile and BEV side d, pixels");
  Flag(*cmd, *a, "--bev-px", &C::model, &C::Model::bev_px,
       "BEV side when larger than the tile (siamese only: the lidar template sees (bev-px - tile-px) / 2 px of "
       "context around the tile, e.g. 128 with 64-px tiles); 0 = the tile's size");
  Flag(*cmd, *a, "--bev-channels", &C::model, &C::Model::bev_channels,
       "BEV channels: occupancy max_height intensity density");
  Flag(*cmd, *a, "--epochs", &C::schedule, &C::Schedule::epochs, "passes over the training frames");
  Flag(*cmd, *a, "--steps", &C::schedule, &C::Schedule::steps, "optimiser steps in total (overrides --epochs)");
  Flag(*cmd, *a, "--candidates-dense-radius", &C::candidates, &C::Candidates::dense_radius_px,
       "dense 1-px candidate grid of (2r+1)^2 tiles around the truth, r in pixels");
  Flag(*cmd, *a, "--candidates-random", &C::candidates, &C::Candidates::random,
       "random distant candidate tiles per frame");
  Flag(*cmd, *a, "--candidates-on-route", &C::candidates, &C::Candidates::on_route,
       "distant candidate tiles centred on other training frames' positions, per frame: "
       "negatives that a 'vehicles are on roads' prior cannot tell from the truth");
  Flag(*cmd, *a, "--candidates-mined", &C::candidates, &C::Candidates::mined,
       "distant candidate tiles per frame drawn from its hard negatives: the places of its map that the model "
       "itself scores highest, mined again every --mine-every steps (dense models: --model siamese)");
  Flag(*cmd, *a, "--mine-every", &C::candidates, &C::Candidates::mine_every,
       "steps between two mining passes of --candidates-mined");
  Flag(*cmd, *a, "--mine-pool", &C::candidates, &C::Candidates::mine_pool,
       "hard negatives kept per frame by each mining pass (its best separated peaks)");
  Flag(*cmd, *a, "--mine-separation-px", &C::candidates, &C::Candidates::mine_separation_px,
       "least distance between two mined negatives of a frame, pixels");
  Flag(*cmd, *a, "--candidates-mask-off-map", &C::candidates, &C::Candidates::mask_off_map,
       "let the dense window reach past the map's border, its tiles off the map masked out of the loss, so that "
       "frames near a border stay in training with a wide window (true/false)");
  Flag(*cmd, *a, "--batch-frames", &C::optim, &C::Optim::batch_frames, "frames per optimiser step");
  Flag(*cmd, *a, "--lr", &C::optim, &C::Optim::lr, "Adam learning rate");
  Flag(*cmd, *a, "--lr-schedule", &C::optim, &C::Optim::lr_schedule,
       "constant or cosine: the learning rate falls from --lr to --lr-min over the run's total steps");
  Flag(*cmd, *a, "--lr-min", &C::optim, &C::Optim::lr_min, "the cosine schedule's last learning rate");
  Flag(*cmd, *a, "--ema-decay", &C::optim, &C::Optim::ema_decay,
       "exponential moving average of the weights, e.g. 0.999: validation, best.ecml and "
       "model.ecml use the average, model-raw.ecml the last weights");
  Flag(*cmd, *a, "--loss", &C::optim, &C::Optim::loss,
       "l1 (paper), smoothl1 (authors' code), ce (cross-entropy of the true tile among the candidates), bce "
       "(match / no-match per candidate: the classifier baseline) or generator-l1 (RSL: L1 of the generated BEV)");
  Flag(*cmd, *a, "--score-chunk", &C::optim, &C::Optim::score_chunk,
       "candidates per forward/backward pass (memory and cache)");
  Flag(*cmd, *a, "--graph-pairs", &C::optim, &C::Optim::graph_pairs,
       "an example with at most this many candidates is back-propagated in one graph (one forward per "
       "candidate); more take two passes bounded in memory by --score-chunk (a second forward); 0 = always two");
  Flag(*cmd, *a, "--bf16", &C::optim, &C::Optim::bf16, "bf16 autocast for the candidate passes (true/false)");
  Flag(*cmd, *a, "--val-fraction", &C::data, &C::Data::val_fraction,
       "share of each drive held out for validation, its last frames");
  Flag(*cmd, *a, "--val-frames", &C::validation, &C::Validation::frames,
       "validation frames per evaluation, 0 = all held out");
  Flag(*cmd, *a, "--frame-stride", &C::data, &C::Data::frame_stride, "use every n-th frame of each drive");
  Flag(*cmd, *a, "--val-map-px", &C::validation, &C::Validation::map_px,
       "side of the validation map cropped around the truth, pixels (paper 192)");
  Flag(*cmd, *a, "--val-heading-noise-deg", &C::validation, &C::Validation::heading_noise_deg,
       "validation heading prior noise, ±degrees (paper 10)");
  Flag(*cmd, *a, "--val-search", &C::validation, &C::Validation::search,
       "validation search: two-stage, exhaustive or cascade (--evaluate-only with --proposal-model)");
  Flag(*cmd, *a, "--val-test-time-turns", &C::validation, &C::Validation::test_time_turns,
       "validation: pool each model's energies over the map and scan turned by 0..N-1 quarter turns (1, 2 or 4; "
       "test-time augmentation, N times the cost)");
  Flag(*cmd, *a, "--val-test-time-mirror", &C::validation, &C::Validation::test_time_mirror,
       "validation: also pool the mirrored views (map flipped east-west, scan left-right; twice the cost; "
       "true/false)");
  Flag(*cmd, *a, "--val-template-turn-deg", &C::validation, &C::Validation::template_turn_deg,
       "validation: dense models score each heading from the BEV at the nearest multiple of twice this angle, "
       "the lidar template turned by the difference (as ecml localize --template-turn-deg; 0: exact)");
  Flag(*cmd, *a, "--heading-noise-deg", &C::data, &C::Data::heading_noise_deg,
       "uniform ±noise added to the OXTS yaw of training BEVs, degrees");
  Flag(*cmd, *a, "--seed", &C::schedule, &C::Schedule::seed, "seed of data order, candidates, augmentation, init");
  Flag(*cmd, *a, "--time-limit-min", &C::schedule, &C::Schedule::time_limit_min,
       "stop after this many minutes with a checkpoint, 0 = none (continue with --resume)");
  Flag(*cmd, *a, "--checkpoint-every", &C::schedule, &C::Schedule::checkpoint_every, "steps between checkpoints");
  Flag(*cmd, *a, "--val-every", &C::schedule, &C::Schedule::val_every, "steps between validations, 0 = each epoch");
  a->threads_flag =
      Flag(*cmd, *a, "--threads", &C::schedule, &C::Schedule::threads, "torch CPU threads (per rank in a group)");
  // Data-parallel training over c10d/Gloo, with torchrun's conventions.
  a->rank_flag =
      cmd->add_option("--rank", a->dist.rank, "this process's rank in a training group (else $RANK; default 0)");
  a->world_flag = cmd->add_option("--world-size", a->dist.world_size,
                                  "ranks in the training group (else $WORLD_SIZE; default 1: no group)");
  a->local_rank_flag =
      cmd->add_option("--local-rank", a->dist.local_rank,
                      "rank on this host, picks cuda:N with --device cuda (else $LOCAL_RANK; default 0)");
  a->addr_flag = cmd->add_option("--master-addr", a->dist.master_addr,
                                 "host of rank 0, where the group meets (else $MASTER_ADDR; default 127.0.0.1)");
  a->port_flag = cmd->add_option("--master-port", a->dist.master_port,
                                 "TCP port of rank 0's rendezvous store (else $MASTER_PORT; default 29500)")
                     ->check(CLI::Range(1, 65535));
  cmd->add_option("--dist-timeout-s", a->dist.timeout_s,
                  "a rank that waits this long for the others (rendezvous, all-reduce) stops with an error")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 86400.0));
  cmd->add_option("--nproc", a->nproc,
                  "start this many local ranks of a training group on this machine (each with --threads cores/N "
                  "unless --threads is given)")
      ->check(CLI::Range(1, 256));
  Flag(*cmd, *a, "--device", &C::schedule, &C::Schedule::device,
       "cpu, cuda or cuda:N");
  cmd->add_option("--evaluate-only", a->evaluate_model,
                  "evaluate this model file on the drives under the paper protocol (no training; --bf16 true for a bf16 search)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--waypoints", a->waypoints, "--evaluate-only: frames evaluated, spread over the drives (paper 100)")
      ->capture_default_str();
  cmd->add_option("--ensemble-with", a->ensemble_with,
                  "--evaluate-only: pool these model files' energies with the evaluated model's (an ensemble: the "
                  "mean of each model's energy over its temperature; repeatable; same tiles and BEV input)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--evaluate-json", a->evaluate_json, "--evaluate-only: write the errors (per frame too) to this JSON file");
  cmd->add_option("--proposal-model", a->proposal_model,
                  "--evaluate-only with --val-search cascade: the dense proposal model (.ecml, --model siamese)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--proposal-ensemble-with", a->proposal_ensemble_with,
                  "--val-search cascade: dense model files pooled with --proposal-model's proposals (repeatable)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--proposal-test-time-turns", a->proposal_test_time_turns,
                  "--val-search cascade: views of each proposal model (1, 2 or 4 quarter turns)")
      ->check(CLI::IsMember({1, 2, 4}))
      ->capture_default_str();
  cmd->add_option("--proposal-pool-weight", a->cascade.proposal_weight,
                  "--val-search cascade: refined energies = the model's over its temperature + this weight times the "
                  "pooled proposal energy (0: the model's alone)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  AddCascadePoseFlag(cmd, &a->cascade.pose, "--val-search cascade: ");
  cmd->add_option("--proposals", a->cascade.proposals, "--val-search cascade: N distinct proposals refined")
      ->capture_default_str();
  cmd->add_option("--proposal-radius-px", a->cascade.radius_px, "--val-search cascade: refinement radius, pixels")
      ->capture_default_str();
  cmd->add_option("--proposal-radius-deg", a->cascade.radius_deg, "--val-search cascade: refinement radius, degrees")
      ->capture_default_str();
  cmd->add_option("--proposal-nms-px", a->cascade.nms_px, "--val-search cascade: suppression radius, pixels")
      ->capture_default_str();
  // The fields that library messages name, as this command's flags.
  NameFields(cmd, {
           {"drive", "--drive"}, {"map", "--map"}, {"data", "--data"}, {"data.sources", "--drive / --data"},
           {"out_dir", "--out"}, {"resume", "--resume"}, {"init_from", "--init-from"}, {"model.arch", "--model"},
           {"optim.batch_frames", "--batch-frames"}, {"optim.lr", "--lr"}, {"optim.loss", "--loss"},
           {"validation.map_px", "--val-map-px"}, {"validation.search", "--val-search"},
           {"proposal_model", "--proposal-model"}, {"proposal_ensemble_paths", "--proposal-ensemble-with"}, {"ensemble_paths", "--ensemble-with"}, {"rank", "--rank"},
           {"world_size", "--world-size"}, {"master_addr", "--master-addr"}, {"master_port", "--master-port"},
           {"timeout_s", "--dist-timeout-s"}, {"source_mpp", "--map-mpp"}});
  Group(cmd, "Protocol", {"--protocol", "--protocol-data", "--shared", "--fold", "--adapt"});
  Group(cmd, "Several processes (c10d/Gloo)",
        {"--nproc", "--rank", "--world-size", "--local-rank", "--master-addr", "--master-port", "--dist-timeout-s"});
  Group(cmd, "Evaluate a model file only",
        {"--evaluate-only", "--waypoints", "--ensemble-with", "--evaluate-json", "--proposal-model",
         "--proposal-ensemble-with", "--proposal-test-time-turns", "--proposal-pool-weight", "--proposals",
         "--proposal-radius-px", "--proposal-radius-deg", "--proposal-nms-px"});
}

}  // namespace ecml::app
